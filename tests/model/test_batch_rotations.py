"""The batch twins in puppetcam.model.batch_rotations agree with the single-rotation helpers on random inputs."""

import math

import numpy as np
import pytest

from puppetcam.model import batch_rotations as batch
from puppetcam.model import rotations as rot

N = 200


def random_quaternions(rng, n=N):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def random_rotation_vectors(rng, n=N, max_angle=math.pi - 1e-3):
    w = rng.normal(size=(n, 3))
    return w * (rng.uniform(0, max_angle, size=(n, 1)) / np.linalg.norm(w, axis=-1, keepdims=True))


def test_matrices_and_quaternions_agree_with_the_single_ones(rng):
    q = random_quaternions(rng) * rng.uniform(0.5, 2.0, size=(N, 1))  # not unit: both normalise
    Rs = batch.matrices_from_quaternions(q)
    assert Rs.shape == (N, 3, 3)
    for qi, Ri in zip(q, Rs):
        np.testing.assert_allclose(Ri, rot.matrix_from_quaternion(qi), atol=1e-14)
    back = batch.quaternions_from_matrices(Rs.reshape(20, 10, 3, 3))
    assert back.shape == (20, 10, 4)
    np.testing.assert_allclose(back.reshape(N, 4), batch.canonical_quaternions(batch.normalise_quaternions(q)),
                               atol=1e-12)


def test_exp_and_log_agree_with_the_matrix_ones(rng):
    w = random_rotation_vectors(rng)
    q = batch.quaternions_from_compact_axis_angles(w)
    for wi, qi in zip(w, q):
        R = rot.matrix_from_compact_axis_angle(wi)
        np.testing.assert_allclose(batch.matrices_from_quaternions(qi), R, atol=1e-12)
        np.testing.assert_allclose(qi, rot.quaternion_from_matrix(R), atol=1e-12)  # w >= 0 below half a turn
    np.testing.assert_allclose(batch.compact_axis_angles_from_quaternions(q), w, atol=1e-12)
    for qi in q:
        np.testing.assert_allclose(batch.compact_axis_angles_from_quaternions(qi),
                                   rot.compact_axis_angle_from_matrix(rot.matrix_from_quaternion(qi)), atol=1e-9)
    tiny = np.array([1e-9, -2e-9, 3e-9])
    np.testing.assert_allclose(batch.compact_axis_angles_from_quaternions(
        batch.quaternions_from_compact_axis_angles(tiny)), tiny, rtol=1e-9)


def test_products_and_inverses_agree_with_matrix_products(rng):
    a, b = random_quaternions(rng), random_quaternions(rng)
    Ra, Rb = batch.matrices_from_quaternions(a), batch.matrices_from_quaternions(b)
    np.testing.assert_allclose(batch.matrices_from_quaternions(batch.concatenate_quaternions(a, b)), Ra @ Rb,
                               atol=1e-12)
    np.testing.assert_allclose(batch.matrices_from_quaternions(batch.conjugate_quaternions(a)),
                               np.swapaxes(Ra, -1, -2), atol=1e-12)
    between = batch.compact_axis_angles_between_quaternions(a, b)
    for i in range(N):
        np.testing.assert_allclose(between[i], rot.compact_axis_angle_from_matrix(Ra[i].T @ Rb[i]), atol=1e-8)


def test_slerp_follows_the_matrix_geodesic(rng):
    a, b = random_quaternions(rng), random_quaternions(rng)
    u = rng.uniform(0, 1, size=N)
    q = batch.quaternion_slerp_batch(a, b, u)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-12)
    for i in range(N):
        Ra, Rb = rot.matrix_from_quaternion(a[i]), rot.matrix_from_quaternion(b[i])
        step = rot.matrix_from_compact_axis_angle(u[i] * rot.compact_axis_angle_from_matrix(Ra.T @ Rb))
        np.testing.assert_allclose(rot.matrix_from_quaternion(q[i]), Ra @ step, atol=1e-8)
    np.testing.assert_allclose(batch.quaternion_slerp_batch(a, b, np.zeros(N)), a, atol=1e-12)
    end = batch.quaternion_slerp_batch(a, b, np.ones(N))
    np.testing.assert_allclose(np.abs(np.sum(end * b, axis=-1)), 1.0, atol=1e-12)  # b or -b: the same rotation


def test_signs_the_short_way(rng):
    q = random_quaternions(rng)
    ref = random_quaternions(rng)
    near = batch.pick_closest_quaternions(q, ref)
    assert np.all(np.sum(near * ref, axis=-1) >= 0) and np.allclose(np.abs(near), np.abs(q))
    canon = batch.canonical_quaternions(q)
    assert np.all(canon[:, 0] >= 0)
    np.testing.assert_allclose(batch.matrices_from_quaternions(canon), batch.matrices_from_quaternions(q),
                               atol=1e-12)
    track = batch.smooth_quaternion_trajectory(q.reshape(40, 5, 4))
    assert np.all(np.sum(track[1:] * track[:-1], axis=-1) >= 0)
    np.testing.assert_allclose(np.abs(track), np.abs(q.reshape(40, 5, 4)))


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_basic_rotations_agree_with_the_single_one(rng, axis):
    angles = rng.uniform(-2 * math.pi, 2 * math.pi, size=50)
    Rs = batch.matrices_from_angles(axis, angles)
    for a, R in zip(angles, Rs):
        np.testing.assert_allclose(R, rot.matrix_from_angle(axis, a), atol=1e-15)
    np.testing.assert_allclose(Rs[0], rot.matrix_from_euler("XYZ"[axis] + "XYZ"[(axis + 1) % 3]
                                                            + "XYZ"[(axis + 2) % 3], [angles[0], 0, 0]), atol=1e-15)


def test_quaternions_from_half_turns_take_each_branch(rng):
    """Half turns and near-half turns (trace <= 0) about axes near x, y and z, with the largest diagonal entry on
    each of the three, beside ordinary rotations: every row round-trips, unit, w >= 0."""
    axes = np.eye(3)[rng.integers(0, 3, 60)] + rng.normal(0, 0.05, (60, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.where(np.arange(60) % 2, math.pi, math.pi - rng.uniform(0, 0.3, 60))
    w = np.concatenate([axes * angles[:, None], random_rotation_vectors(rng, 20, 1.0)])
    R = np.array([rot.matrix_from_compact_axis_angle(v) for v in w])
    assert {int(np.argmax(np.diag(m))) for m, t in zip(R, np.trace(R, axis1=1, axis2=2)) if t <= 0} == {0, 1, 2}
    q = batch.quaternions_from_matrices(R)
    assert np.all(q[:, 0] >= 0)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-14)
    np.testing.assert_allclose(batch.matrices_from_quaternions(q), R, atol=1e-12)
    for Ri, qi in zip(R, q):
        np.testing.assert_array_equal(rot.quaternion_from_matrix(Ri), qi)
