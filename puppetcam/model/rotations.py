"""Rotation helpers on single rotations, named for what they take and give (``matrix_from_quaternion``), and the
checks every boundary that takes a rotation uses (:func:`check_rotation_matrix`, :func:`check_unit_quaternions`).
Their twins over stacks of rotations are in :mod:`puppetcam.model.batch_rotations`.

Conventions, stated once: rotation matrices act on column vectors (``p_parent = R @ p_child``);
quaternions are ``q_wxyz`` (scalar first, unit norm); a *compact axis-angle* is the rotation vector, axis times
angle, shape (3,); Euler sequences are *intrinsic* and written in upper case, e.g. ``"ZXY"`` means
``R = Rz(a) @ Rx(b) @ Ry(c)``. Angles are radians.
"""

from __future__ import annotations

import math

import numpy as np

_AXES = {"X": 0, "Y": 1, "Z": 2}
# How far from orthonormal (max |R^T R - I|) a rotation matrix and from 1 a unit quaternion's norm may be: far
# above float64 round-off after long products of rotations, far below any real mistake (a scale, a shear)
ROTATION_TOL = 1e-6
QUATERNION_TOL = 1e-6
_EYE = np.eye(3)


def _first_bad(mask):
    """Index (a tuple, or ``()`` for a scalar) of the first True in ``mask``."""
    return tuple(int(i) for i in np.unravel_index(int(np.argmax(mask)), mask.shape)) if mask.ndim else ()


def _det3(R):
    """Determinant of one 3x3 matrix, in scalars (np.linalg.det costs more than a View's whole check)."""
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def check_rotation_matrix(R, *, name, stacked=False, tol=ROTATION_TOL):
    """``R`` as a new float64 array, or ValueError naming ``name`` and what is wrong.

    R : ndarray, shape (3, 3), or (N, 3, 3) with ``stacked=True``; finite, orthonormal within ``tol``
    (max |R^T R - I|) and of determinant +1 (a reflection is refused).
    """
    R = np.array(R, dtype=float)
    if R.shape[-2:] != (3, 3) or R.ndim != (3 if stacked else 2):
        raise ValueError(f"{name} must have shape {'(N, 3, 3)' if stacked else '(3, 3)'}, got {R.shape}")
    # one matrix in scalars: a View is made for every camera of every solve, and array reductions cost 2-3 us each
    err = np.abs(np.swapaxes(R, -1, -2) @ R - _EYE).reshape(-1, 9).max(axis=1) if stacked \
        else float(np.abs(R.T @ R - _EYE).max())
    if not (err <= tol).all() if stacked else not err <= tol:  # (NaN and inf fail here too)
        finite = np.isfinite(R)
        if not finite.all():
            bad = _first_bad(~finite)
            raise ValueError(f"{name} must be finite, got {R[bad]} at {list(bad)}")
        at = f" (matrix {int(np.argmax(err > tol))})" if stacked else ""
        raise ValueError(f"{name} is not a rotation matrix: orthonormality error {np.max(err):.2g} > {tol:g}{at}")
    det = np.linalg.det(R) if stacked else _det3(R)
    if (det < 0).any() if stacked else det < 0:
        at = f" (matrix {int(np.argmax(det < 0))})" if stacked else ""
        raise ValueError(f"{name} is not a rotation matrix: determinant {np.min(det):.3g}, a reflection{at}")
    return R


def check_unit_quaternions(q, *, name, tol=QUATERNION_TOL):
    """``q`` as a new float64 array, or ValueError naming ``name`` and what is wrong.

    q : ndarray, shape (..., 4), (w, x, y, z) quaternions, finite, of norm 1 within ``tol``.
    """
    q = np.array(q, dtype=float)
    if q.ndim < 1 or q.shape[-1] != 4:
        raise ValueError(f"{name} must have shape (..., 4) (w, x, y, z), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"{name} must be finite")
    err = np.abs(np.linalg.norm(q, axis=-1) - 1.0)
    if np.any(err > tol):
        raise ValueError(f"{name} must hold unit quaternions (w, x, y, z); norm error {err.max():.3g}")
    return q


def cross_product_matrix(v):
    """Cross-product matrix: ``cross_product_matrix(v) @ w == np.cross(v, w)``.

    v : ndarray, shape (3,)  ->  ndarray, shape (3, 3)
    """
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


_I1 = [1, 2, 0]
_I2 = [2, 0, 1]


def cross(a, b):
    """Cross product over the last axis, broadcasting; faster than ``np.cross`` on small arrays."""
    return a[..., _I1] * b[..., _I2] - a[..., _I2] * b[..., _I1]


def matrix_from_compact_axis_angle(omega):
    """Rotation matrix of the rotation vector ``omega`` (axis times angle), by Rodrigues' formula (the exponential
    map of SO(3); the solver's jitted kernels have their own copy).

    omega : ndarray, shape (3,)  ->  ndarray, shape (3, 3)
    """
    x, y, z = float(omega[0]), float(omega[1]), float(omega[2])
    theta2 = x * x + y * y + z * z
    if theta2 < 1e-12:
        # second-order Taylor expansion keeps small increments exact enough and avoids 0/0
        return np.array([[1.0 - 0.5 * (y * y + z * z), -z + 0.5 * x * y, y + 0.5 * x * z],
                         [z + 0.5 * x * y, 1.0 - 0.5 * (x * x + z * z), -x + 0.5 * y * z],
                         [-y + 0.5 * x * z, x + 0.5 * y * z, 1.0 - 0.5 * (x * x + y * y)]])
    theta = math.sqrt(theta2)
    s = math.sin(theta) / theta
    c = (1.0 - math.cos(theta)) / theta2
    return np.array([[1.0 - c * (y * y + z * z), -s * z + c * x * y, s * y + c * x * z],
                     [s * z + c * x * y, 1.0 - c * (x * x + z * z), -s * x + c * y * z],
                     [-s * y + c * x * z, s * x + c * y * z, 1.0 - c * (x * x + y * y)]])


def matrix_from_axis_angle(axis, angle):
    """Rotation by ``angle`` about the unit vector ``axis``: shape (3,), float -> shape (3, 3)."""
    return matrix_from_compact_axis_angle(np.asarray(axis, dtype=float) * angle)


def compact_axis_angle_from_matrix(R):
    """Rotation vector of a rotation matrix (inverse of :func:`matrix_from_compact_axis_angle`, the logarithm map),
    angle in [0, pi].

    R : ndarray, shape (3, 3)  ->  ndarray, shape (3,)
    """
    R = np.asarray(R, dtype=float)
    cos_theta = min(1.0, max(-1.0, 0.5 * (np.trace(R) - 1.0)))
    theta = math.acos(cos_theta)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if theta < 1e-6:
        return 0.5 * w
    if math.pi - theta < 1e-4:
        # near pi the antisymmetric part vanishes: take the axis from the symmetric part
        S = 0.5 * (R + R.T) - cos_theta * np.eye(3)  # = (1 - cos theta) a a^T
        i = int(np.argmax(np.diag(S)))
        axis = S[:, i] / np.linalg.norm(S[:, i])
        if w @ axis < 0:
            axis = -axis
        return axis * theta
    return w * (theta / (2.0 * math.sin(theta)))


def matrix_from_two_vectors(a, b):
    """Smallest rotation taking direction ``a`` onto direction ``b``: shape (3,), (3,) -> (3, 3)."""
    a = np.asarray(a, dtype=float) / np.linalg.norm(a)
    b = np.asarray(b, dtype=float) / np.linalg.norm(b)
    v = cross(a, b)
    s = np.linalg.norm(v)
    c = float(a @ b)
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        # opposite: half a turn about any axis perpendicular to a
        perp = cross(a, np.eye(3)[int(np.argmin(np.abs(a)))])
        return matrix_from_axis_angle(perp / np.linalg.norm(perp), math.pi)
    return matrix_from_axis_angle(v / s, math.atan2(s, c))


def matrix_from_angle(axis, angle):
    """Rotation by ``angle`` about one coordinate axis (0 x, 1 y, 2 z): int, float -> shape (3, 3)."""
    c, s = math.cos(angle), math.sin(angle)
    if axis == 0:
        return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    if axis == 1:
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def check_euler_sequence(seq):
    """ValueError unless ``seq`` is three distinct upper-case axes such as ``"ZXY"``."""
    if not (isinstance(seq, str) and len(seq) == 3 and all(ch in _AXES for ch in seq)
            and seq[0] != seq[1] and seq[1] != seq[2] and len(set(seq)) == 3):
        raise ValueError(f"euler sequence must be three distinct axes such as 'ZXY', got {seq!r}")


def matrix_from_euler(seq, angles):
    """``R = R_seq[0](a0) @ R_seq[1](a1) @ R_seq[2](a2)`` (intrinsic): str, shape (3,) -> (3, 3)."""
    check_euler_sequence(seq)
    R = np.eye(3)
    for ch, a in zip(seq, angles):
        R = R @ matrix_from_angle(_AXES[ch], float(a))
    return R


def euler_from_matrix(seq, R):
    """Both intrinsic Euler angle solutions of ``R`` for a sequence of three distinct axes.

    Returns ndarray, shape (2, 3): the solution with the middle angle in [-pi/2, pi/2] first, then its
    twin (a0 + pi, pi - a1, a2 + pi), angles wrapped to (-pi, pi]. At gimbal lock both rows are equal
    splits of the locked angle.
    """
    check_euler_sequence(seq)
    i, j, k = (_AXES[ch] for ch in seq)
    # sign of the permutation (i, j, k): +1 for cyclic orders XYZ, YZX, ZXY
    sign = 1.0 if (j - i) % 3 == 1 else -1.0
    R = np.asarray(R, dtype=float)
    sb = max(-1.0, min(1.0, sign * R[i, k]))
    b = math.asin(sb)
    if abs(sb) < 1.0 - 1e-12:
        a = math.atan2(-sign * R[j, k], R[k, k])
        c = math.atan2(-sign * R[i, j], R[i, i])
    else:
        a = 0.0
        c = math.atan2(sign * R[k, j], R[j, j])
    first = np.array([a, b, c])
    twin = np.array([a + math.pi, math.pi - b, c + math.pi])
    return wrap_angle(np.stack([first, twin]))


def wrap_angle(angle):
    """Angles wrapped to (-pi, pi]; works on scalars and arrays."""
    return -((-np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi)


def quaternion_from_matrix(R):
    """Unit quaternion ``q_wxyz`` (scalar first) with w >= 0 of a rotation matrix: shape (3, 3) -> (4,)."""
    from .batch_rotations import quaternions_from_matrices  # (the one formula; that module imports this one)

    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3):
        raise ValueError(f"R must have shape (3, 3), got {R.shape}")
    return quaternions_from_matrices(R)


def matrix_from_quaternion(q):
    """Rotation matrix of a (not necessarily unit) quaternion ``q_wxyz`` (scalar first): shape (4,) -> (3, 3)."""
    from .batch_rotations import matrices_from_quaternions  # (the one formula; that module imports this one)

    q = np.asarray(q, dtype=float)
    if q.shape != (4,):
        raise ValueError(f"q must have shape (4,), got {q.shape}")
    return matrices_from_quaternions(q)


def mean_rotation(Rs):
    """Chordal L2 mean of rotation matrices (K, 3, 3): the rotation nearest their arithmetic mean."""
    U, _, Vt = np.linalg.svd(np.sum(np.asarray(Rs, dtype=float), axis=0))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ D @ Vt
