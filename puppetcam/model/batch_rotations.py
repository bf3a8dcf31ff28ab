"""Batched unit-quaternion arithmetic for interpolation on the rotation group.

Quaternions are ``q_wxyz`` (scalar first), as everywhere in puppetcam; every function broadcasts over the
leading axes: ``q`` has shape (..., 4). Rotation vectors (axis times angle, radians) have shape (..., 3).
"""

from __future__ import annotations

import numpy as np


def multiply(a, b):
    """Hamilton product ``a * b`` (rotate by b, then by a): shapes (..., 4), (..., 4) -> (..., 4)."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def conjugate(q):
    """Inverse of a unit quaternion: shape (..., 4)."""
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def log(q):
    """Rotation vector of unit quaternions (angle in [0, 2*pi) as given; pass shortest-arc ones for [0, pi]).

    q : (..., 4) -> (..., 3)
    """
    q = np.asarray(q, dtype=float)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 0])
    # angle / s -> 2 / w as s -> 0
    with np.errstate(invalid="ignore", divide="ignore"):
        factor = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0 / np.where(q[..., 0] == 0, 1.0, q[..., 0]))
    return v * factor[..., None]


def exp(omega):
    """Unit quaternion of rotation vectors: (..., 3) -> (..., 4)."""
    omega = np.asarray(omega, dtype=float)
    theta = np.linalg.norm(omega, axis=-1)
    half = 0.5 * theta
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(theta > 1e-12, np.sin(half) / np.where(theta > 1e-12, theta, 1.0), 0.5 - theta ** 2 / 48.0)
    return np.concatenate([np.cos(half)[..., None], omega * k[..., None]], axis=-1)


def same_hemisphere(q, reference):
    """``q`` with its sign flipped where it lies more than 90 degrees (in 4D) from ``reference``: the shortest arc."""
    q = np.asarray(q, dtype=float)
    d = np.sum(q * reference, axis=-1, keepdims=True)
    return np.where(d < 0.0, -q, q)


def relative(a, b):
    """Shortest-arc rotation vector taking a to b in a's body frame, ``log(a^-1 b)``: (..., 4) x2 -> (..., 3)."""
    d = multiply(conjugate(a), b)
    d = np.where(d[..., :1] < 0.0, -d, d)
    return log(d)


def slerp(a, b, u):
    """Spherical linear interpolation along the shortest arc, ``a * exp(u * log(a^-1 b))``.

    a, b : (..., 4); u : broadcastable to the leading shape (0 gives a, 1 gives b) -> (..., 4)
    """
    u = np.asarray(u, dtype=float)
    return normalise(multiply(a, exp(relative(a, b) * u[..., None])))


def normalise(q):
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def canonical(q):
    """The sign with w >= 0 (q and -q are the same rotation)."""
    q = np.asarray(q, dtype=float)
    return np.where(q[..., :1] < 0.0, -q, q)


def to_matrix(q):
    """Rotation matrices of (not necessarily unit) quaternions: (..., 4) -> (..., 3, 3)."""
    w, x, y, z = np.moveaxis(normalise(q), -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def from_matrix(R):
    """Unit quaternions with w >= 0 of rotation matrices: (..., 3, 3) -> (..., 4)."""
    from .rotations import quaternion_wxyz_from_matrix

    R = np.asarray(R, dtype=float)
    flat = R.reshape(-1, 3, 3)
    out = np.array([quaternion_wxyz_from_matrix(m) for m in flat]).reshape(R.shape[:-2] + (4,))
    return out
