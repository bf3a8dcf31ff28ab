"""The solver with markers off their joints' centres (puppet format version 2): the compiled Jacobian, the
cold starts, the one-view depth choices and the canonicalisation."""

import math

import numpy as np
import pytest

from puppetcam.model import Skeleton, pose_from_angles
from puppetcam.solve import build_problem, solve
from puppetcam.solve import init
from puppetcam.solve.limits import canonicalise
from puppetcam.solve.residuals import linearise
from puppetcam.solve.solver import skeleton
from puppetcam.solve.state import State, retract
from puppetcam.synth.problems import make_problem, perturb, random_pose
from puppetcam.synth.proportions import random_puppet
from solve_helpers import joint_error_pct, max_error_pct


@pytest.fixture(scope="module")
def offset_puppet(puppet):
    return random_puppet(puppet, np.random.default_rng(2024))


def _numeric(skel, problem, state, n, h=1e-6):
    cols = []
    for k in range(n):
        x = np.zeros(n)
        x[k] = h
        ep = linearise(skel, problem, retract(skel, state, x))[0]
        x[k] = -h
        em = linearise(skel, problem, retract(skel, state, x))[0]
        cols.append(-(ep - em) / (2 * h))
    return np.stack(cols, axis=1)


@pytest.mark.parametrize("cameras", [1, 2])
def test_compiled_jacobian_with_offsets_matches_finite_differences(offset_puppet, rng, cameras):
    p = offset_puppet
    skel = skeleton(p)
    assert skel.has_marker_offsets
    pr = make_problem(p, rng, n_cameras=cameras)
    pose, views = perturb(p, pr, rng, joint_deg=20)
    problem = build_problem(p, pr.points_px, pr.cameras)
    state = State.from_pose(pose, np.stack([v.R_cam_from_root for v in views]),
                            np.stack([v.t_cam_from_root for v in views]))
    e, J, _, _ = linearise(skel, problem, state)
    np.testing.assert_allclose(J, _numeric(skel, problem, state, J.shape[1]), atol=1e-5 * np.abs(J).max())
    # the elbow marker sits off the hinge: the elbow's own column moves it (it would not at the centre)
    m = p.marker_names.index("l_elbow")
    d = list(skel.dof_joint).index(p.index("l_elbow"))
    rows = np.flatnonzero(problem.obs_marker == m)
    assert len(rows) and np.abs(J[2 * rows[0]:2 * rows[0] + 2, d]).max() > 0.1  # exactly zero at the centre


def test_residuals_vanish_at_the_truth_with_offsets(offset_puppet, rng):
    pr = make_problem(offset_puppet, rng, n_cameras=2, noise_px=0.0)
    skel = skeleton(offset_puppet)
    problem = build_problem(offset_puppet, pr.points_px, pr.cameras)
    state = State.from_pose(pr.pose, np.stack([v.R_cam_from_root for v in pr.views]),
                            np.stack([v.t_cam_from_root for v in pr.views]))
    e, _, _, _ = linearise(skel, problem, state)
    assert np.abs(e).max() < 1e-9


def test_two_cameras_solve_random_puppets_with_offsets(puppet):
    rng = np.random.default_rng(77)
    for _ in range(6):
        p = random_puppet(puppet, rng, symmetric=bool(rng.integers(2)))
        pr = make_problem(p, rng, n_cameras=2, noise_px=0.5)
        result = solve(p, pr.points_px, pr.cameras)
        assert result and result.rms_px < 1.5
        assert joint_error_pct(p, result.pose, pr.pose) < 1.0


def test_pose_from_points_puts_off_centre_markers_on_their_points(offset_puppet, rng):
    skel = Skeleton(offset_puppet)
    for _ in range(5):
        pose = random_pose(offset_puppet, rng)
        points = skel.marker_positions(pose.R_local)
        R_local, hinge = init.pose_from_points(skel, points, exact=True)
        err = np.linalg.norm(skel.marker_positions(R_local) - points, axis=1) / offset_puppet.height_m
        assert err.max() < 1e-4, err
        rough = init.pose_from_points(skel, points)[0]  # the analytic angles alone miss by ~1 %
        assert np.linalg.norm(skel.marker_positions(rough) - points, axis=1).max() > err.max()


@pytest.mark.xfail(strict=True, reason="known gap (issue 14): with markers off-centre one camera finds the true "
                   "depth configuration less often (measured 1 of 8 against 5 of 8 for the centred figure)")
def test_one_camera_offsets_cost_no_hypotheses(offset_puppet):
    """Correct by search: each off-centre limb marker is tried at several distances from its parent (its hinge
    swings it), so one camera finds the true depth configuration among its hypotheses about as often as for the
    same figure with its markers at the centres (seeded problems, the default number of hypotheses)."""
    centred = offset_puppet.with_marker_offsets(np.zeros((15, 3)))
    found = {}
    for p in (offset_puppet, centred):
        rng = np.random.default_rng(5)
        hits = 0
        for _ in range(8):
            pr = make_problem(p, rng, n_cameras=1, noise_px=0.0)
            result = solve(p, pr.points_px, pr.cameras)
            hits += min(max_error_pct(p, h.pose, pr.pose) for h in result.hypotheses) < 2.0
        found[Skeleton(p).has_marker_offsets] = hits
    assert found[True] >= found[False] - 1 and found[True] >= 2, found


def test_canonicalisation_never_moves_an_off_centre_marker(puppet, offset_puppet):
    # an elbow bent backwards (out of its [0, 150] range) under a ball shoulder: canonicalisation would turn the
    # shoulder half a turn about the bone and negate the elbow
    angles = np.zeros(puppet.n_internal)
    elbow = puppet.index("l_elbow")
    col = sum(j.n_dof for j in puppet.joints[:elbow])
    angles[col] = -math.radians(40.0)
    for p, should_flip in ((puppet, True), (offset_puppet, False)):
        skel = skeleton(p)
        pose = pose_from_angles(p, angles)
        state = State.from_pose(pose, np.eye(3)[None], np.array([[0.0, 0.0, 1.0]]))
        before = skel.marker_positions(state.R_local)
        flipped = canonicalise(skel, state)
        after = skel.marker_positions(state.R_local)
        assert (elbow in flipped) == should_flip
        assert np.abs(after - before).max() < 1e-9 * p.height_m + 1e-15
