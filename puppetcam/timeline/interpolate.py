"""Evaluating keys between their times: stepped holds, slerp, and a C1 cubic on the rotation group.

Each key's ``interpolation`` governs the segment from that key to the next. Before the first key the
animation holds the first key, after the last key the last.

* **stepped**: the key's values until the next key.
* **linear**: joint and root rotations by slerp (the shortest arc), hinge angles and the root position linearly.
* **smooth**: rotations by a cubic Bezier curve on the rotation group, evaluated with De Casteljau's construction
  out of slerps (Shoemake 1985); hinge angles and the root position by a cubic Hermite curve. The tangent at a
  key is the mean of the slopes of the segments either side (one-sided at the first and last key), so the
  curve passes through every key with a continuous velocity. Rotations are never blended as Euler angles.

Hinge joints follow their interpolated angle (not the slerp of their quaternions), so a hinge stays a rotation
about its axis and keeps angles beyond half a turn.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.batch_rotations import (canonical_quaternions, compact_axis_angles_between_quaternions,
                                     concatenate_quaternions, quaternion_slerp_batch,
                                     quaternions_from_compact_axis_angles)


@dataclass(frozen=True)
class KeyArrays:
    """The keys of a timeline as arrays, ready for evaluation.

    times : (K,) increasing; q : (K, N + 1, 4) joint quaternions with the root's last; values : (K, H + 3) the
    hinge angles of the H hinge joints then the root position; modes : (K,) interpolation codes (0 stepped,
    1 linear, 2 smooth); hinge_joints : (H,) joint indices; hinge_axes : (H, 3); n_joints : N.
    """

    times: np.ndarray
    q: np.ndarray
    values: np.ndarray
    modes: np.ndarray
    hinge_joints: np.ndarray
    hinge_axes: np.ndarray
    n_joints: int


MODE_CODES = {"stepped": 0, "linear": 1, "smooth": 2}


def key_arrays(keys, hinge_joints, hinge_axes) -> KeyArrays:
    """Pack a sorted sequence of :class:`Keyframe` for :func:`evaluate`."""
    if not keys:
        raise ValueError("the timeline has no keys to evaluate")
    hinge_joints = np.asarray(hinge_joints, dtype=int)
    times = np.array([k.time_s for k in keys])
    q = np.array([np.vstack([k.q_wxyz, k.root_q_wxyz]) for k in keys])
    values = np.array([np.concatenate([k.hinge_rad[hinge_joints], k.root_t_m]) for k in keys])
    modes = np.array([MODE_CODES[k.interpolation] for k in keys])
    return KeyArrays(times, q, values, modes, hinge_joints, np.asarray(hinge_axes, dtype=float).reshape(-1, 3),
                     keys[0].n_joints)


def _slopes(times, q, values):
    """Per key: body-frame angular velocities (K, N + 1, 3) and value slopes (K, H + 3), per second."""
    K = len(times)
    omega = np.zeros(q.shape[:2] + (3,))
    slope = np.zeros(values.shape)
    if K < 2:
        return omega, slope
    dt = np.diff(times)
    seg_w = compact_axis_angles_between_quaternions(q[:-1], q[1:]) / dt[:, None, None]  # (K-1, N+1, 3)
    seg_v = np.diff(values, axis=0) / dt[:, None]
    omega[0], omega[-1] = seg_w[0], seg_w[-1]
    slope[0], slope[-1] = seg_v[0], seg_v[-1]
    omega[1:-1] = 0.5 * (seg_w[:-1] + seg_w[1:])
    slope[1:-1] = 0.5 * (seg_v[:-1] + seg_v[1:])
    return omega, slope


def evaluate(keys: KeyArrays, t):
    """The animation at times ``t``.

    t : (F,) seconds. Returns (q, values): (F, N + 1, 4) joint quaternions (root last) with hinge joints
    rebuilt from their angles, and (F, H + 3) hinge angles then root position.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if t.ndim != 1 or not np.all(np.isfinite(t)):
        raise ValueError("sample times must be a finite 1-D array")
    times, q, values, modes = keys.times, keys.q, keys.values, keys.modes
    K = len(times)
    seg = np.clip(np.searchsorted(times, t, side="right") - 1, 0, K - 1)
    out_q = q[seg].copy()
    out_v = values[seg].copy()
    moving = (t > times[seg]) & (seg < K - 1) & (modes[seg] > 0)
    lin = moving & (modes[seg] == 1)
    if lin.any():
        i = seg[lin]
        u = (t[lin] - times[i]) / (times[i + 1] - times[i])
        out_q[lin] = quaternion_slerp_batch(q[i], q[i + 1], u[:, None])
        out_v[lin] = values[i] + u[:, None] * (values[i + 1] - values[i])
    smooth = moving & (modes[seg] == 2)
    if smooth.any():
        omega, slope = _slopes(times, q, values)
        i = seg[smooth]
        h = times[i + 1] - times[i]
        u = (t[smooth] - times[i]) / h
        # Bezier control points a third of the way along each end's tangent
        third = (h / 3.0)[:, None, None]
        c1 = concatenate_quaternions(q[i], quaternions_from_compact_axis_angles(omega[i] * third))
        c2 = concatenate_quaternions(q[i + 1], quaternions_from_compact_axis_angles(-omega[i + 1] * third))
        uu = u[:, None]
        # de Casteljau on the sphere
        a, b, c = (quaternion_slerp_batch(q[i], c1, uu), quaternion_slerp_batch(c1, c2, uu),
                   quaternion_slerp_batch(c2, q[i + 1], uu))
        out_q[smooth] = quaternion_slerp_batch(quaternion_slerp_batch(a, b, uu), quaternion_slerp_batch(b, c, uu),
                                               uu)
        u2, u3 = u * u, u * u * u
        h00, h10, h01, h11 = 2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, -2 * u3 + 3 * u2, u3 - u2
        out_v[smooth] = (h00[:, None] * values[i] + (h10 * h)[:, None] * slope[i]
                         + h01[:, None] * values[i + 1] + (h11 * h)[:, None] * slope[i + 1])
    H = len(keys.hinge_joints)
    if H and moving.any():
        out_q[np.ix_(moving, keys.hinge_joints)] = canonical_quaternions(
            quaternions_from_compact_axis_angles(keys.hinge_axes[None] * out_v[moving][:, :H, None]))
    return out_q, out_v
