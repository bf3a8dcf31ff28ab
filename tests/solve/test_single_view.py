"""One camera: ranked distinct hypotheses instead of a silent pick."""

import numpy as np

from puppetcam.solve import SolverOptions, solve
from puppetcam.synth.problems import make_problem

from solve_helpers import max_error_pct


def test_hypotheses_are_distinct_ranked_and_fit_the_image(puppet):
    rng = np.random.default_rng(21)
    for _ in range(5):
        pr = make_problem(puppet, rng, n_cameras=1)
        result = solve(puppet, pr.points_px, pr.cameras)
        hyps = result.hypotheses
        assert result and 2 <= len(hyps) <= SolverOptions().n_hypotheses
        assert "hypotheses" in result.message
        for h in hyps:
            assert h.rms_px < 1.5  # mirror twins fit the image equally well
        for a in range(len(hyps)):
            for b in range(a):
                assert max_error_pct(puppet, hyps[a].pose, hyps[b].pose) > 2.0


def test_truth_is_among_the_hypotheses(puppet):
    """Every limb's depth choice is enumerated: with enough hypotheses kept the truth is always there (up to
    the 2 %-of-height resolution below which two hypotheses count as the same)."""
    rng = np.random.default_rng(5)
    found = 0
    n = 12
    for _ in range(n):
        pr = make_problem(puppet, rng, n_cameras=1, noise_px=0.0)
        result = solve(puppet, pr.points_px, pr.cameras, options=SolverOptions(n_hypotheses=256))
        found += min(max_error_pct(puppet, h.pose, pr.pose) for h in result.hypotheses) < 2.0
    assert found == n


def test_too_few_torso_markers(puppet, rng):
    pr = make_problem(puppet, rng, n_cameras=1)
    pts = pr.points_px.copy()
    for name in ("pelvis", "chest", "head", "l_hip", "r_hip"):
        pts[0, puppet.marker_names.index(name)] = np.nan
    result = solve(puppet, pts, pr.cameras)
    assert not result and "markers" in result.message
    pts[0] = pr.points_px[0]
    for name in ("pelvis", "chest", "head", "l_hip", "r_hip"):  # the limbs' all there: still two torso markers
        pts[0, puppet.marker_names.index(name)] = np.nan
    pts[0, puppet.marker_names.index("pelvis")] = np.nan
    result = solve(puppet, np.concatenate([pts, pts]), [pr.cameras[0]] * 2)
    assert not result and "torso markers" in result.message


def test_three_torso_markers_place_one_camera(puppet, rng):
    """P3P's solutions from three torso markers, ranked by the limbs: the truth is among the hypotheses."""
    from puppetcam.model import Skeleton

    sk = Skeleton(puppet)
    found = 0
    for _ in range(6):
        pr = make_problem(puppet, rng, n_cameras=1, noise_px=0.3)
        pts = pr.points_px.copy()
        for name in ("pelvis", "head", "l_hip", "r_hip"):
            pts[0, puppet.marker_names.index(name)] = np.nan
        result = solve(puppet, pts, pr.cameras)
        assert result and len(result.hypotheses) >= 1
        truth = sk.marker_positions(pr.pose.R_local)
        errors = [np.linalg.norm(sk.marker_positions(h.pose.R_local) - truth, axis=1).mean() / puppet.height_m
                  for h in result.hypotheses]
        found += min(errors) < 0.02
    assert found >= 4


def test_the_pose_prior_puts_the_truth_first_more_often_on_held_out_real_poses(puppet):
    """Real-motion poses of the held-out clips (bundled, so no ../shared needed), one camera each: ranked
    with the prior learned from the other clips, the right configuration comes first more often."""
    from puppetcam.bench.single import run_population
    from puppetcam.model.pose_prior import default_pose_prior
    from puppetcam.synth import prior_clips

    frames = prior_clips.poses_of(prior_clips.held_out_motions(puppet))
    poses = [frames[i] for i in np.random.default_rng(8).choice(len(frames), 24, replace=False)]
    without = run_population(puppet, poses, False, seed=9)
    with_prior = run_population(puppet, poses, default_pose_prior(), seed=9)
    assert with_prior["ranked_first_right"] > without["ranked_first_right"]
    assert with_prior["right_in_top4"] >= without["right_in_top4"]
