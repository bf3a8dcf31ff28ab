"""The messages of the pose stream (docs/stream.md), built from puppetcam's values and serialised as JSON lines.

Version :data:`VERSION` of protocol :data:`PROTOCOL`. Every message is one JSON object on one line (UTF-8, ``\\n``
at the end) with ``"v"`` (the protocol version) and ``"type"``: ``hello`` (the puppet's skeleton, sent first on
every connection), ``pose`` (one solved frame), ``key`` (a key was made: its pose), ``bye`` (the stream ends).
Quaternions are ``[w, x, y, z]``; lengths are the puppet's metres in puppetcam's y-up world frame
(:mod:`puppetcam.timeline.keyframe`). Non-finite numbers become null (JSON has no NaN).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..model.kinematics import Skeleton
from ..model.puppet import Puppet
from ..timeline.keyframe import root_placement_from_view
from .client import DEFAULT_PORT, PROTOCOL, VERSION  # noqa: F401  (one definition, shared with the client)

WORLD = "y-up, metres of the puppet; p_world = R(root.q_wxyz) @ p_root + root.t_m"


@njit(cache=True, nogil=True)
def _quaternion_rows(R, out):
    """Shepperd's method row by row: the largest of the four candidate divisors, so every rotation is accurate;
    then unit length and w >= 0. R (K, 3, 3) -> out (K, 4)."""
    for k in range(R.shape[0]):
        m = R[k]
        c0 = 1.0 + m[0, 0] + m[1, 1] + m[2, 2]
        c1 = 1.0 + m[0, 0] - m[1, 1] - m[2, 2]
        c2 = 1.0 - m[0, 0] + m[1, 1] - m[2, 2]
        c3 = 1.0 - m[0, 0] - m[1, 1] + m[2, 2]
        if c0 >= c1 and c0 >= c2 and c0 >= c3:
            s = 2.0 * math.sqrt(c0)
            w, x, y, z = s / 4, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
        elif c1 >= c2 and c1 >= c3:
            s = 2.0 * math.sqrt(c1)
            w, x, y, z = (m[2, 1] - m[1, 2]) / s, s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
        elif c2 >= c3:
            s = 2.0 * math.sqrt(c2)
            w, x, y, z = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s
        else:
            s = 2.0 * math.sqrt(c3)
            w, x, y, z = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4
        n = math.sqrt(w * w + x * x + y * y + z * z)
        if w < 0:
            n = -n
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = w / n, x / n, y / n, z / n


def quaternions(R):
    """Unit quaternions ``q_wxyz`` (w >= 0) of rotation matrices: (K, 3, 3) -> (K, 4). Compiled: the stream
    converts every frame, and numpy's per-call overhead on 15 joints cost 0.4 ms."""
    R = np.ascontiguousarray(R, dtype=float)
    out = np.empty((R.shape[0], 4))
    _quaternion_rows(R, out)
    return out


def _round_list(a, digits=7):
    """Arrays as nested lists of floats rounded to ``digits`` (0.1 um, 1e-7 of a quaternion: below every
    tolerance, and a third shorter on the wire); non-finite values become None."""
    out = np.round(np.asarray(a, dtype=float), digits).tolist()
    if not np.isfinite(a).all():
        return _nulls(out)
    return out


def _nulls(x):
    if isinstance(x, list):
        return [_nulls(v) for v in x]
    return x if math.isfinite(x) else None


def _float(x):
    x = float(x)
    return round(x, 6) if math.isfinite(x) else None


def hello_message(puppet: Puppet, *, session: str = "", source: str = "") -> dict:
    """The first message on every connection: the puppet's skeleton.

    joints : in order, parents first, each with ``name``, ``parent`` (a name, null for the root) and ``offset_m``
    (its position in the parent's frame at rest; every joint's rest orientation is the world's axes, so these are
    also world-space offsets of the rest pose) and ``child``: the child its bone points to (the first one
    listed), null for a leaf. session : changes each time a publisher starts (a client sees a new stream)."""
    joints = []
    for i, j in enumerate(puppet.joints):
        kids = puppet.children(i)
        joints.append({"name": j.name, "parent": None if j.parent < 0 else puppet.joints[j.parent].name,
                       "offset_m": [float(v) for v in j.offset_m], "dof": j.dof,
                       "child": puppet.joints[kids[0]].name if kids else None})
    return {"v": VERSION, "type": "hello", "protocol": PROTOCOL, "session": session, "source": source,
            "world": WORLD, "puppet": {"name": puppet.name, "height_m": float(puppet.height_m), "joints": joints}}


def pose_fields(skeleton: Skeleton, R_local, R_world_from_root, t_world_from_root) -> dict:
    """The pose part of a pose or key message.

    R_local : (N, 3, 3) each joint's rotation relative to its rest orientation; R_world_from_root (3, 3),
    t_world_from_root (3,) the root's placement. Returns q_wxyz (N, 4), root {q_wxyz, t_m}, positions_m (N, 3):
    every joint's origin in the world (forward kinematics, so a client need not do it)."""
    R_local = np.asarray(R_local, dtype=float)
    origin = skeleton.forward(R_local)[1]
    R = np.asarray(R_world_from_root, dtype=float)
    t = np.asarray(t_world_from_root, dtype=float)
    n = len(R_local)
    q = quaternions(np.concatenate([R_local, R[None]]))
    # one rounding pass over everything, then cut into rows (numpy's overhead per call dominates at this size)
    flat = _round_list(np.concatenate([q.ravel(), t, (origin @ R.T + t).ravel()]))
    rows4 = [flat[i:i + 4] for i in range(0, 4 * n + 4, 4)]
    base = 4 * n + 7
    return {"q_wxyz": rows4[:n], "root": {"q_wxyz": rows4[n], "t_m": flat[4 * n + 4:base]},
            "positions_m": [flat[base + i:base + i + 3] for i in range(0, 3 * n, 3)]}


def frame_message(skeleton: Skeleton, seq: int, stamp: float, fit, *, reference_camera: int = 0,
                  R_world_from_cam=None, t_world_from_cam=None) -> dict:
    """A pose message from a :class:`puppetcam.pipeline.FrameFit`: its first (chosen) solution placed through the
    view of ``reference_camera`` (the first camera with a view when that one has none), in the world frame the
    keys use. A failed frame is ``"ok": false`` with its reason and no pose."""
    msg = {"v": VERSION, "type": "pose", "seq": int(seq), "stamp": stamp, "frame": int(fit.index),
           "time_s": _float(fit.time_s)}
    r = fit.result
    views = () if r is None else r.views
    ref = reference_camera if 0 <= reference_camera < len(views) and views[reference_camera] is not None else \
        next((c for c, v in enumerate(views) if v is not None), None)
    if fit.failed or r is None or r.pose is None or ref is None:
        msg.update(ok=False, reason=fit.reason or (r.message if r is not None else "no pose"))
        return msg
    R, t = root_placement_from_view(views[ref], R_world_from_cam=R_world_from_cam, t_world_from_cam=t_world_from_cam)
    msg.update(ok=True, rms_px=_float(r.rms_px), cameras=sum(v is not None for v in views),
               recovered=bool(fit.recovered), **pose_fields(skeleton, r.pose.R_local, R, t))
    if r.joint_std_mm is not None:
        msg["joint_std_mm"] = _round_list(r.joint_std_mm, 3)
    return msg


@dataclass(frozen=True)
class PlainPose:
    """A pose to stream that is no solver's fit (:meth:`puppetcam.stream.Publisher.publish_pose`)."""

    R_local: np.ndarray
    R_world_from_root: np.ndarray
    t_world_from_root: np.ndarray
    time_s: float
    frame: int | None = None
    rms_px: float = math.nan


def plain_pose_message(skeleton: Skeleton, seq: int, stamp: float, pose: PlainPose) -> dict:
    msg = {"v": VERSION, "type": "pose", "seq": int(seq), "stamp": stamp,
           "frame": None if pose.frame is None else int(pose.frame), "time_s": _float(pose.time_s), "ok": True,
           "rms_px": _float(pose.rms_px)}
    msg.update(pose_fields(skeleton, pose.R_local, pose.R_world_from_root, pose.t_world_from_root))
    return msg


def key_message(skeleton: Skeleton, seq: int, stamp: float, key) -> dict:
    """A key message from a :class:`puppetcam.timeline.Keyframe`: its time on puppetcam's timeline, the frames it
    came from and its pose (so a client keys exactly what puppetcam keyed, not the last pose it showed)."""
    from ..model.batch_rotations import matrices_from_quaternions

    msg = {"v": VERSION, "type": "key", "seq": int(seq), "stamp": stamp, "time_s": _float(key.time_s),
           "frames": [int(f) for f in key.source_frames], "rms_px": _float(key.rms_px), "review": key.review,
           "ok": True}
    msg.update(pose_fields(skeleton, matrices_from_quaternions(key.q_wxyz), matrices_from_quaternions(key.root_q_wxyz),
                           key.root_t_m))
    return msg


def bye_message(reason: str = "") -> dict:
    return {"v": VERSION, "type": "bye", "reason": reason}


def encode(msg: dict) -> bytes:
    """One message as its line: compact JSON, UTF-8, a newline at the end."""
    return json.dumps(msg, separators=(",", ":"), allow_nan=False).encode("utf-8") + b"\n"
