import itertools
import math

import numpy as np
import pytest

from puppetcam.model import rotations as rot

SEQUENCES = ["".join(p) for p in itertools.permutations("XYZ")]


def random_rotation(rng):
    axis = rng.normal(size=3)
    return rot.axis_angle_matrix(axis / np.linalg.norm(axis), rng.uniform(0, math.pi))


def test_exp_log_round_trip(rng):
    for _ in range(50):
        w = rng.normal(size=3)
        w *= rng.uniform(0, math.pi - 1e-3) / np.linalg.norm(w)
        R = rot.exp_so3(w)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(rot.log_so3(R), w, atol=1e-9)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-5, math.pi - 1e-6, math.pi])
def test_log_at_the_edges(angle):
    axis = np.array([0.3, -0.5, 0.81])
    axis /= np.linalg.norm(axis)
    R = rot.axis_angle_matrix(axis, angle)
    np.testing.assert_allclose(rot.exp_so3(rot.log_so3(R)), R, atol=1e-7)


def test_exp_matches_skew_series():
    w = np.array([1e-7, -2e-7, 3e-7])
    np.testing.assert_allclose(rot.exp_so3(w), np.eye(3) + rot.skew(w), atol=1e-13)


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
        q = rot.quaternion_wxyz_from_matrix(R)
        assert q[0] >= 0 and abs(np.linalg.norm(q) - 1) < 1e-12
        np.testing.assert_allclose(rot.matrix_from_quaternion_wxyz(q), R, atol=1e-12)


def test_rotation_between_and_cross(rng):
    for _ in range(20):
        a, b = rng.normal(size=(2, 3))
        R = rot.rotation_between(a, b)
        np.testing.assert_allclose(R @ (a / np.linalg.norm(a)), b / np.linalg.norm(b), atol=1e-12)
        np.testing.assert_allclose(rot.cross(a, b), np.cross(a, b), atol=1e-12)
    a = np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(rot.rotation_between(a, -a) @ a, -a, atol=1e-12)
