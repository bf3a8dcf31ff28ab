"""Bad input gets a clear error or a result that says it failed: never a crash, never NaN in a pose."""

import numpy as np
import pytest

from puppetcam.model import default_intrinsics
from puppetcam.model.views import Rig
from puppetcam.solve import points_from_mapping, solve
from puppetcam.synth.problems import make_problem


@pytest.fixture
def problem(puppet, rng):
    return make_problem(puppet, rng)


def test_all_missing_is_a_failed_result(puppet, problem):
    pts = np.full_like(problem.points_px, np.nan)
    result = solve(puppet, pts, problem.cameras)
    assert not result and "too few markers" in result.message
    assert result.pose is None and result.residuals_px.shape == pts.shape[:2]


def test_too_few_markers_for_the_unknowns(puppet, problem):
    pts = problem.points_px.copy()
    pts[:, 3:] = np.nan  # 3 markers per camera: 12 measurements for 28 unknowns
    result = solve(puppet, pts, problem.cameras)
    assert not result and "12 measurements for 28 unknowns" in result.message


def test_camera_seeing_almost_nothing(puppet, problem):
    pts = problem.points_px.copy()
    pts[1, 2:] = np.nan
    result = solve(puppet, pts, problem.cameras)
    assert not result and "camera(s) [1]" in result.message


def test_infinite_coordinate_is_an_error_naming_the_marker(puppet, problem):
    pts = problem.points_px.copy()
    pts[1, puppet.marker_names.index("l_knee"), 0] = np.inf
    with pytest.raises(ValueError, match=r"points_px\[1\].*'l_knee'.*NaN"):
        solve(puppet, pts, problem.cameras)


def test_wrong_marker_count(puppet, problem):
    with pytest.raises(ValueError, match=r"shape \(cameras, 15, 2\)"):
        solve(puppet, problem.points_px[:, :14], problem.cameras)


def test_camera_count_mismatch(puppet, problem):
    with pytest.raises(ValueError, match="2 camera.*1 camera intrinsics"):
        solve(puppet, problem.points_px, problem.cameras[:1])
    with pytest.raises(ValueError, match="rig describes 3"):
        solve(puppet, problem.points_px, problem.cameras, rig=Rig(np.tile(np.eye(3), (3, 1, 1)), np.zeros((3, 3))))
    with pytest.raises(ValueError, match="Intrinsics"):
        solve(puppet, problem.points_px, [None, None])


def test_points_for_a_joint_the_puppet_lacks(puppet):
    with pytest.raises(ValueError, match="no marker 'tail'"):
        points_from_mapping(puppet, [{"head": (1.0, 2.0), "tail": (3.0, 4.0)}])
    pts = points_from_mapping(puppet, [{"head": (1.0, 2.0)}])
    assert pts.shape == (1, 15, 2) and np.isfinite(pts).sum() == 2


def test_garbage_points_fail_without_nan(puppet, rng):
    cams = [default_intrinsics(640, 480)] * 2
    for _ in range(5):
        pts = rng.uniform(0, 640, size=(2, 15, 2))
        result = solve(puppet, pts, cams)
        if result.pose is not None:
            assert np.all(np.isfinite(result.pose.R_local))
        assert np.isfinite(result.rms_px) or not result
        if not result:
            assert result.message


def test_bad_rig_is_rejected():
    with pytest.raises(ValueError, match="R_cam_from_rig is not a rotation matrix"):
        Rig(np.full((2, 3, 3), 2.0), np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"\(C, 3, 3\)"):
        Rig(np.eye(3), np.zeros(3))


def test_bad_options_and_starts(puppet, problem):
    from puppetcam.solve import SolverOptions

    with pytest.raises(ValueError, match="huber_px"):
        SolverOptions(huber_px=0)
    with pytest.raises(ValueError, match="n_hypotheses"):
        SolverOptions(n_hypotheses=0)
    with pytest.raises(ValueError, match="start must be"):
        solve(puppet, problem.points_px, problem.cameras, start=[1, 2])
    with pytest.raises(ValueError, match="view"):
        solve(puppet, problem.points_px, problem.cameras, start=(problem.pose, problem.views[:1]))
