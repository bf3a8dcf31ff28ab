"""The cold start when no camera sees four torso markers: P3P from three, or the torso triangulated through a
locked rig from markers each camera sees only in part."""

import numpy as np
import pytest

from puppetcam.model import Skeleton
from puppetcam.solve import Rig, solve
from puppetcam.synth.problems import make_problem


def _torso(puppet):
    rigid = puppet.rigid_joints()
    return [m for m, i in enumerate(puppet.marker_joints) if rigid[i]]


def _error_pct(puppet, result, problem):
    sk = Skeleton(puppet)
    d = np.linalg.norm(sk.marker_positions(result.pose.R_local) - sk.marker_positions(problem.pose.R_local), axis=1)
    return 100 * d.mean() / puppet.height_m


def _rig_of(problem):
    """The true rig of a two-camera problem, camera 0's frame as the rig's."""
    (R0, t0), (R1, t1) = [(v.R_cam_from_root, v.t_cam_from_root) for v in problem.views]
    return Rig(np.stack([np.eye(3), R1 @ R0.T]), np.stack([np.zeros(3), t1 - R1 @ R0.T @ t0]))


def test_a_locked_rig_places_the_figure_from_torso_markers_no_camera_sees_three_of(puppet, rng):
    torso = _torso(puppet)
    errors = []
    for _ in range(12):
        pr = make_problem(puppet, rng, n_cameras=2, noise_px=0.5)
        pts = pr.points_px.copy()
        shared = torso[1:4]  # seen by both cameras; every other torso marker hidden from both
        for m in torso:
            if m not in shared:
                pts[:, m] = np.nan
        pts[0, shared[0]] = np.nan  # so each camera sees only two torso markers
        pts[1, shared[0]] = np.nan
        pts[0, torso[5]] = pr.points_px[0, torso[5]]
        pts[1, torso[5]] = pr.points_px[1, torso[5]]
        assert all(np.isfinite(pts[c, torso, 0]).sum() <= 3 for c in range(2))
        result = solve(puppet, pts, pr.cameras, rig=_rig_of(pr))
        assert result, result.message
        errors.append(_error_pct(puppet, result, pr))
    assert np.median(errors) < 0.6 and max(errors) < 1.5, errors


def test_free_views_with_three_torso_markers_a_camera(puppet, rng):
    torso = _torso(puppet)
    good = 0
    for _ in range(12):
        pr = make_problem(puppet, rng, n_cameras=2, noise_px=0.5)
        pts = pr.points_px.copy()
        pts[:, torso[3:]] = np.nan
        result = solve(puppet, pts, pr.cameras)
        good += bool(result) and _error_pct(puppet, result, pr) < 1.0
    assert good >= 9


def test_without_enough_torso_the_failure_says_so(puppet, rng):
    pr = make_problem(puppet, rng, n_cameras=2)
    pts = pr.points_px.copy()
    pts[:, _torso(puppet)[2:]] = np.nan
    result = solve(puppet, pts, pr.cameras, rig=_rig_of(pr))
    assert not result and "torso markers" in result.message and "two cameras" in result.message


@pytest.mark.parametrize("case", ["one pixel", "nearly one pixel", "collinear"])
def test_degenerate_points_fail_cleanly(puppet, rng, case):
    """Points OpenCV's PnP cannot take (all at one pixel, in a line) give a failed result, never an exception."""
    pr = make_problem(puppet, rng, n_cameras=2)
    pts = pr.points_px.copy()
    if case == "one pixel":
        pts[:] = (320.0, 240.0)
    elif case == "nearly one pixel":
        pts[:] = (320.0, 240.0) + rng.normal(0, 1e-9, pts.shape)
    else:
        pts[..., 1] = 240.0
    result = solve(puppet, pts, pr.cameras)
    assert not result and result.message
    assert result.pose is None or np.all(np.isfinite(result.joint_std_deg))


def test_absurd_inputs_are_refused_by_name(puppet, rng):
    from puppetcam.model.camera import Intrinsics

    pr = make_problem(puppet, rng, n_cameras=2)
    pts = pr.points_px.copy()
    pts[1, 3] = (1e200, 5.0)
    with pytest.raises(ValueError, match="points_px\\[1\\].*l_shoulder"):
        solve(puppet, pts, pr.cameras)
    K = np.array(pr.cameras[0].K)
    K[0, 0] = 1e12
    with pytest.raises(ValueError, match="focal lengths"):
        Intrinsics(K, np.zeros(5), 640, 480)
    with pytest.raises(ValueError, match="distortion"):
        Intrinsics(pr.cameras[0].K, np.array([1e6, 0, 0, 0, 0]), 640, 480)


def test_only_the_torso_gives_the_prior_as_the_limbs_uncertainty(puppet, rng):
    pr = make_problem(puppet, rng, n_cameras=2)
    pts = np.full_like(pr.points_px, np.nan)
    pts[:, _torso(puppet)] = pr.points_px[:, _torso(puppet)]
    result = solve(puppet, pts, pr.cameras)
    assert result
    assert np.all(np.isfinite(result.joint_std_deg)) and np.all(np.isfinite(result.joint_std_mm))
    elbow = puppet.index("l_elbow")
    assert result.joint_std_deg[elbow] == pytest.approx(np.degrees(puppet.joints[elbow].sigma[0]), rel=0.05)
