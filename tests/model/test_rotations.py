import itertools
import math

import numpy as np
import pytest

from puppetcam.model import rotations as rot

SEQUENCES = ["".join(p) for p in itertools.permutations("XYZ")]


def random_rotation(rng):
    axis = rng.normal(size=3)
    return rot.matrix_from_axis_angle(axis / np.linalg.norm(axis), rng.uniform(0, math.pi))


def test_exp_log_round_trip(rng):
    for _ in range(50):
        w = rng.normal(size=3)
        w *= rng.uniform(0, math.pi - 1e-3) / np.linalg.norm(w)
        R = rot.matrix_from_compact_axis_angle(w)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(rot.compact_axis_angle_from_matrix(R), w, atol=1e-9)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-5, math.pi - 1e-6, math.pi])
def test_log_at_the_edges(angle):
    axis = np.array([0.3, -0.5, 0.81])
    axis /= np.linalg.norm(axis)
    R = rot.matrix_from_axis_angle(axis, angle)
    np.testing.assert_allclose(rot.matrix_from_compact_axis_angle(rot.compact_axis_angle_from_matrix(R)), R, atol=1e-7)


def test_exp_matches_skew_series():
    w = np.array([1e-7, -2e-7, 3e-7])
    np.testing.assert_allclose(rot.matrix_from_compact_axis_angle(w), np.eye(3) + rot.cross_product_matrix(w), atol=1e-13)


@pytest.mark.parametrize("seq", SEQUENCES)
def test_euler_round_trip_both_branches(seq, rng):
    for _ in range(30):
        R = random_rotation(rng)
        branches = rot.euler_from_matrix(seq, R)
        for angles in branches:
            np.testing.assert_allclose(rot.matrix_from_euler(seq, angles), R, atol=1e-9)


def test_euler_rejects_bad_sequence():
    with pytest.raises(ValueError, match="euler sequence"):
        rot.matrix_from_euler("XXY", [0, 0, 0])


def test_quaternion_round_trip(rng):
    for _ in range(50):
        R = random_rotation(rng)
        q = rot.quaternion_from_matrix(R)
        assert q[0] >= 0 and abs(np.linalg.norm(q) - 1) < 1e-12
        np.testing.assert_allclose(rot.matrix_from_quaternion(q), R, atol=1e-12)


def test_rotation_between_and_cross(rng):
    for _ in range(20):
        a, b = rng.normal(size=(2, 3))
        R = rot.matrix_from_two_vectors(a, b)
        np.testing.assert_allclose(R @ (a / np.linalg.norm(a)), b / np.linalg.norm(b), atol=1e-12)
        np.testing.assert_allclose(rot.cross(a, b), np.cross(a, b), atol=1e-12)
    a = np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(rot.matrix_from_two_vectors(a, -a) @ a, -a, atol=1e-12)


@pytest.mark.parametrize("R,problem", [
    (np.diag([1.0, 1.0, -1.0]), "determinant -1, a reflection"),
    (np.diag([1.0, 1.0, 1.001]), "orthonormality error 0.002 > 1e-06"),
    (np.array([[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), "orthonormality error"),
    (np.where(np.eye(3) > 0, 1.0, np.nan), r"must be finite, got nan at \[0, 1\]"),
    (np.eye(3)[:2], r"must have shape \(3, 3\), got \(2, 3\)"),
    (np.eye(4), r"must have shape \(3, 3\), got \(4, 4\)"),
    (np.stack([np.eye(3)] * 2), r"must have shape \(3, 3\), got \(2, 3, 3\)"),
])
def test_check_rotation_matrix_names_the_field_and_the_fault(R, problem):
    with pytest.raises(ValueError, match=rf"^R_cam_from_rig (is not a rotation matrix: )?{problem}"):
        rot.check_rotation_matrix(R, name="R_cam_from_rig")


def test_check_rotation_matrix_returns_a_float_copy_and_takes_stacks(rng):
    R_int = np.eye(3, dtype=int)
    out = rot.check_rotation_matrix(R_int, name="R")
    assert out.dtype == np.float64 and out is not R_int and np.array_equal(out, np.eye(3))
    # round-off of a long product of rotations is well inside the tolerance
    R = np.eye(3)
    for _ in range(1000):
        R = R @ random_rotation(rng)
    rot.check_rotation_matrix(R, name="R")
    stack = np.stack([random_rotation(rng) for _ in range(4)])
    assert rot.check_rotation_matrix(stack, name="Rs", stacked=True).shape == (4, 3, 3)
    stack[2] = np.diag([-1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=r"^Rs is not a rotation matrix: determinant -1, a reflection \(matrix 2\)"):
        rot.check_rotation_matrix(stack, name="Rs", stacked=True)
    with pytest.raises(ValueError, match=r"^Rs must have shape \(N, 3, 3\), got \(3, 3\)"):
        rot.check_rotation_matrix(np.eye(3), name="Rs", stacked=True)


@pytest.mark.parametrize("q,problem", [
    ([1.0, 0.0, 0.0, 0.1], r"must hold unit quaternions \(w, x, y, z\); norm error 0.00499"),
    ([[1.0, 0.0, 0.0, 0.0], [0.5, 0.5, 0.5, 0.5 + 1e-3]], "must hold unit quaternions"),
    ([1.0, np.nan, 0.0, 0.0], "must be finite"),
    ([1.0, 0.0, 0.0], r"must have shape \(\.\.\., 4\) \(w, x, y, z\), got \(3,\)"),
    (1.0, r"must have shape \(\.\.\., 4\)"),
])
def test_check_unit_quaternions_names_the_field_and_the_fault(q, problem):
    with pytest.raises(ValueError, match=rf"^root_q_wxyz {problem}"):
        rot.check_unit_quaternions(q, name="root_q_wxyz")


def test_check_unit_quaternions_returns_float_arrays():
    q = rot.check_unit_quaternions([[1, 0, 0, 0], [0, 0, 0, -1]], name="q")
    assert q.dtype == np.float64 and q.shape == (2, 4)


def test_a_view_refuses_what_is_not_a_rotation():
    from puppetcam.model import View

    View(np.eye(3), np.zeros(3))
    with pytest.raises(ValueError, match="^R_cam_from_root is not a rotation matrix: determinant -1"):
        View(np.diag([1.0, 1.0, -1.0]), np.zeros(3))
    with pytest.raises(ValueError, match="^R_cam_from_root is not a rotation matrix: orthonormality"):
        View(2.0 * np.eye(3), np.zeros(3))
    with pytest.raises(ValueError, match="^R_cam_from_root must be finite"):
        View(np.full((3, 3), np.nan), np.zeros(3))
    with pytest.raises(ValueError, match="^t_cam_from_root must be finite numbers of shape"):
        View(np.eye(3), [0.0, np.inf, 0.0])
    with pytest.raises(ValueError, match=r"^t_cam_from_root must be finite numbers of shape \(3,\), got \(2,\)"):
        View(np.eye(3), [0.0, 0.0])
