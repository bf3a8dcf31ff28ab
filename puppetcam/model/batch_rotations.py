"""Rotation helpers over stacks of rotations: the batch twins of :mod:`puppetcam.model.rotations`.

Quaternions are ``q_wxyz`` (scalar first), as everywhere in puppetcam; every function broadcasts over the
leading axes: ``q`` has shape (..., 4). Compact axis-angles (rotation vectors, axis times angle, radians) have
shape (..., 3), rotation matrices (..., 3, 3). The timeline interpolates with these on the rotation group.
"""

from __future__ import annotations

import numpy as np



def concatenate_quaternions(a, b):
    """Hamilton product ``a * b`` (rotate by b, then by a): shapes (..., 4), (..., 4) -> (..., 4)."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def conjugate_quaternions(q):
    """Inverse of unit quaternions: shape (..., 4)."""
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def compact_axis_angles_from_quaternions(q):
    """Rotation vectors of unit quaternions (the logarithm map; angle in [0, 2*pi) as given: pass shortest-arc
    ones for [0, pi]).

    q : (..., 4) -> (..., 3)
    """
    q = np.asarray(q, dtype=float)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 0])
    # angle / s -> 2 / w as s -> 0
    with np.errstate(invalid="ignore", divide="ignore"):
        factor = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0),
                          2.0 / np.where(q[..., 0] == 0, 1.0, q[..., 0]))
    return v * factor[..., None]


def quaternions_from_compact_axis_angles(omega):
    """Unit quaternions of rotation vectors (the exponential map): (..., 3) -> (..., 4)."""
    omega = np.asarray(omega, dtype=float)
    theta = np.linalg.norm(omega, axis=-1)
    half = 0.5 * theta
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(theta > 1e-12, np.sin(half) / np.where(theta > 1e-12, theta, 1.0), 0.5 - theta ** 2 / 48.0)
    return np.concatenate([np.cos(half)[..., None], omega * k[..., None]], axis=-1)


def pick_closest_quaternions(q, reference):
    """``q`` with its sign flipped where it lies more than 90 degrees (in 4D) from ``reference``: the shortest arc.

    q : (..., 4); reference : broadcastable to it -> (..., 4)
    """
    q = np.asarray(q, dtype=float)
    d = np.sum(q * reference, axis=-1, keepdims=True)
    return np.where(d < 0.0, -q, q)


def smooth_quaternion_trajectory(q):
    """Signs flipped so consecutive quaternions along the first axis have a positive dot product (a sampled
    curve whose components a player interpolates takes the short way): (F, ..., 4) -> (F, ..., 4), a copy."""
    q = np.array(q, dtype=float)
    for f in range(1, q.shape[0]):
        q[f] = pick_closest_quaternions(q[f], q[f - 1])
    return q


def compact_axis_angles_between_quaternions(a, b):
    """Shortest-arc rotation vectors taking a to b in a's body frame, ``log(a^-1 b)``: (..., 4) x2 -> (..., 3)."""
    return compact_axis_angles_from_quaternions(canonical_quaternions(
        concatenate_quaternions(conjugate_quaternions(a), b)))


def quaternion_slerp_batch(a, b, u):
    """Spherical linear interpolation along the shortest arc, ``a * exp(u * log(a^-1 b))``.

    a, b : (..., 4); u : broadcastable to the leading shape (0 gives a, 1 gives b) -> (..., 4)
    """
    u = np.asarray(u, dtype=float)
    step = quaternions_from_compact_axis_angles(compact_axis_angles_between_quaternions(a, b) * u[..., None])
    return normalise_quaternions(concatenate_quaternions(a, step))


def normalise_quaternions(q):
    """Quaternions scaled to unit norm: (..., 4) -> (..., 4)."""
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def canonical_quaternions(q):
    """The sign with w >= 0 (q and -q are the same rotation): (..., 4) -> (..., 4)."""
    q = np.asarray(q, dtype=float)
    return np.where(q[..., :1] < 0.0, -q, q)


def matrices_from_quaternions(q):
    """Rotation matrices of (not necessarily unit) quaternions ``q_wxyz``: (..., 4) -> (..., 3, 3)."""
    w, x, y, z = np.moveaxis(normalise_quaternions(q), -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def quaternions_from_matrices(R):
    """Unit quaternions ``q_wxyz`` with w >= 0 of rotation matrices: (..., 3, 3) -> (..., 4)."""
    R = np.asarray(R, dtype=float)
    m = R.reshape(-1, 3, 3)
    q = np.empty((len(m), 4))
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    pos = tr > 0.0  # from the trace where it is positive, else from the largest diagonal entry (stable)
    s = 2.0 * np.sqrt(tr[pos] + 1.0)
    p = m[pos]
    q[pos] = np.stack([0.25 * s, (p[:, 2, 1] - p[:, 1, 2]) / s, (p[:, 0, 2] - p[:, 2, 0]) / s,
                       (p[:, 1, 0] - p[:, 0, 1]) / s], axis=1)
    rest = np.flatnonzero(~pos)
    big = np.argmax(np.diagonal(m[rest], axis1=1, axis2=2), axis=1)
    for i in range(3):
        n = rest[big == i]
        if not n.size:
            continue
        j, k = (i + 1) % 3, (i + 2) % 3
        p = m[n]
        s = 2.0 * np.sqrt(np.maximum(1.0 + p[:, i, i] - p[:, j, j] - p[:, k, k], 1e-300))
        q[n, 0] = (p[:, k, j] - p[:, j, k]) / s
        q[n, 1 + i] = 0.25 * s
        q[n, 1 + j] = (p[:, j, i] + p[:, i, j]) / s
        q[n, 1 + k] = (p[:, k, i] + p[:, i, k]) / s
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.where(q[:, :1] >= 0, q, -q).reshape(R.shape[:-2] + (4,))


def matrices_from_angles(axis, angles):
    """Rotations by ``angles`` about one coordinate axis (0 x, 1 y, 2 z): (F,) -> (F, 3, 3)."""
    angles = np.asarray(angles, dtype=float)
    c, s = np.cos(angles), np.sin(angles)
    out = np.zeros((len(angles), 3, 3))
    a, b = [(1, 2), (2, 0), (0, 1)][axis]
    out[:, axis, axis] = 1.0
    out[:, a, a] = c
    out[:, b, b] = c
    out[:, a, b] = -s
    out[:, b, a] = s
    return out
