"""BVH export: the puppet's hierarchy and its animation sampled at a frame rate.

The hierarchy follows the puppet: the root joint with six channels (``Xposition Yposition Zposition Zrotation
Xrotation Yrotation``), every other joint with three (``Zrotation Xrotation Yrotation``), and an ``End Site`` at
each leaf joint, a short stub (a third of the leaf's own bone, in its direction) so that importers give the
leaf bone a length. Offsets and root positions are in metres of the puppet times the export scale
(:func:`puppetcam.export.common.export_scale`). A BVH joint has no rest orientation of its own, exactly like a
puppet joint, so each joint's channels are its local rotation ``R_local`` as intrinsic ZXY Euler angles in
degrees: ``R = Rz(z) @ Rx(x) @ Ry(y)``, the channel order being the order the rotations apply in, which is how
Blender, bvhio and MotionBuilder read BVH. The root's rotation and position are its placement in the world frame
(y up). Euler angles are made continuous from frame to frame (no jumps of 360 degrees, the nearer of the two
Euler solutions) so that importers that interpolate between frames turn the short way. ``names`` writes the
joints under another convention's names (Mixamo's: :mod:`puppetcam.export.names`).

The file is built as a :class:`BvhDocument` (hierarchy plus a motion table) and then serialised. A value the file
cannot hold (a NaN or an infinity, e.g. a position too large for the scale) is refused with a ValueError naming the
joint, the channel and the time, before anything is written; the options are bounded as
:mod:`puppetcam.export.common` says.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..fileio import atomic_write_text
from ..model.puppet import Puppet
from ..model.rotations import euler_from_matrix
from ..timeline import Samples, Timeline
from .common import DEFAULT_FPS, check_export, check_finite, sample_for_export
from .names import joint_names

ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
JOINT_CHANNELS = ("Zrotation", "Xrotation", "Yrotation")
EULER = "ZXY"
END_SITE_FRACTION = 1.0 / 3.0


@dataclass(frozen=True)
class BvhJoint:
    """One joint of the hierarchy: offset (3,) from its parent; end_site (3,) or None; children: BvhJoint tuple."""

    name: str
    offset: np.ndarray
    channels: tuple
    children: tuple
    end_site: np.ndarray | None = None


@dataclass(frozen=True)
class BvhDocument:
    """A BVH file before serialisation: the hierarchy, the frame time, and motion (F, channels) in file order."""

    root: BvhJoint
    frame_time_s: float
    motion: np.ndarray


def depth_first(puppet: Puppet):
    """Joint indices in the order a BVH file lists them (depth first, children in puppet order)."""
    order, stack = [], [0]
    while stack:
        i = stack.pop()
        order.append(i)
        stack.extend(reversed(puppet.children(i)))
    return order


def _continuous_euler(R, previous):
    """ZXY angles (3,) of R nearest ``previous`` (3,) among both solutions and whole turns (NaN for a matrix that
    is not finite: the caller refuses it by name)."""
    best, best_d = np.full(3, np.nan), np.inf
    for branch in euler_from_matrix(EULER, R):
        shifted = branch + 2 * np.pi * np.round((previous - branch) / (2 * np.pi))
        d = float(np.sum((shifted - previous) ** 2))
        if d < best_d:
            best, best_d = shifted, d
    return best


def euler_tracks(R):
    """Continuous ZXY Euler angles of a rotation track: (F, 3, 3) -> (F, 3) radians."""
    out = np.empty((R.shape[0], 3))
    previous = np.zeros(3)
    for f in range(R.shape[0]):
        previous = out[f] = _continuous_euler(R[f], previous)
    return out


def channel_names(puppet: Puppet):
    """``"joint channel"`` for every column of the motion table, in file order."""
    order = depth_first(puppet)
    return [f"{puppet.joints[i].name} {c}" for i in order for c in (ROOT_CHANNELS if i == 0 else JOINT_CHANNELS)]


def bvh_document(puppet: Puppet, samples: Samples, *, scale=1.0, names="puppet") -> BvhDocument:
    """The file of ``samples`` with the joints named by the convention ``names``
    (:func:`puppetcam.export.names.joint_names`; ValueError naming the joint, channel and time of a value that is
    not finite)."""
    order = depth_first(puppet)
    file_names = joint_names(puppet, names)

    def build(i):
        j = puppet.joints[i]
        kids = puppet.children(i)
        end = None
        if not kids:
            stub = np.asarray(j.offset_m, dtype=float) * END_SITE_FRACTION
            end = stub * scale if np.linalg.norm(stub) > 0 else np.array([0.0, 0.1 * puppet.height_m * scale, 0.0])
        return BvhJoint(file_names[i], np.asarray(j.offset_m, dtype=float) * scale,
                        ROOT_CHANNELS if i == 0 else JOINT_CHANNELS, tuple(build(k) for k in kids), end)

    for j in puppet.joints:
        offset = np.asarray(j.offset_m, dtype=float) * scale
        if not np.all(np.isfinite(offset)):
            raise ValueError(f"BVH: the offset of joint {j.name} times the scale {scale!r} is not finite")
    R_local = samples.R_local
    # the root joint's frame in the world: its placement times its own (fixed, identity) local rotation
    R_root = np.einsum("fij,fjk->fik", samples.R_world_from_root, R_local[:, 0])
    with np.errstate(over="ignore"):  # too large: refused by name below
        columns = [samples.root_t_m * scale, np.degrees(euler_tracks(R_root))]
    for i in order[1:]:
        columns.append(np.degrees(euler_tracks(R_local[:, i])))
    motion = np.concatenate(columns, axis=1)
    check_finite(motion, what="BVH", times_s=samples.times, columns=channel_names(puppet))
    return BvhDocument(build(0), 1.0 / samples.fps, motion)


def _fmt(v):
    s = f"{v:.6f}"
    return "0.000000" if s == "-0.000000" else s


def format_bvh(doc: BvhDocument) -> str:
    lines = ["HIERARCHY"]

    def emit(joint, depth, is_root):
        pad = "\t" * depth
        lines.append(f"{pad}{'ROOT' if is_root else 'JOINT'} {joint.name}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}\tOFFSET {' '.join(_fmt(v) for v in joint.offset)}")
        lines.append(f"{pad}\tCHANNELS {len(joint.channels)} {' '.join(joint.channels)}")
        for child in joint.children:
            emit(child, depth + 1, False)
        if joint.end_site is not None:
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{",
                          f"{pad}\t\tOFFSET {' '.join(_fmt(v) for v in joint.end_site)}", f"{pad}\t}}"])
        lines.append(f"{pad}}}")

    emit(doc.root, 0, True)
    lines += ["MOTION", f"Frames: {doc.motion.shape[0]}", f"Frame Time: {doc.frame_time_s:.8f}"]
    lines.extend(" ".join(_fmt(v) for v in row) for row in doc.motion)
    return "\n".join(lines) + "\n"


def write_bvh(path: str | os.PathLike, timeline: Timeline, *, fps: float = DEFAULT_FPS,
              height_m: float | None = None, names: str = "puppet") -> int:
    """Sample ``timeline`` at ``fps`` and write it as BVH (atomically).

    Parameters
    ----------
    path : str or os.PathLike
        The ``.bvh`` file to write (replaced when it exists).
    timeline : Timeline
        The keys (``ReplayReport.timeline``, ``Project.timeline``).
    fps : float, default 30
        Frames per second of the motion.
    height_m : float, optional
        Scale the figure to this standing height in metres (default: the puppet's own size).
    names : {"puppet", "mixamo", "mixamorig"}, default "puppet"
        The joint names written: the puppet's own, Mixamo's (``Hips``, ``LeftArm``, ...) or Mixamo's with the
        ``mixamorig:`` prefix of its downloaded rigs (:mod:`puppetcam.export.names`, docs/export.md).

    Returns
    -------
    int
        The number of frames written.

    Raises
    ------
    ValueError
        Before anything is written, for an fps, height_m or frame count out of bounds
        (:mod:`puppetcam.export.common`), a value that is not finite, an unknown ``names`` or a puppet with
        joints that convention has no name for.

    Examples
    --------
    >>> import puppetcam
    >>> from puppetcam.model import rest_pose
    >>> from puppetcam.timeline import keyframe_from_pose
    >>> puppet = puppetcam.default_puppet()
    >>> timeline = puppetcam.Timeline(puppet, [keyframe_from_pose(0.0, rest_pose(puppet)),
    ...                                        keyframe_from_pose(2.0, rest_pose(puppet))])
    >>> puppetcam.export.write_bvh("rest.bvh", timeline, fps=24, height_m=1.8)
    49
    >>> open("rest.bvh").readline().strip()
    'HIERARCHY'
    >>> puppetcam.export.write_bvh("rest_mixamo.bvh", timeline, names="mixamo")
    61
    >>> open("rest_mixamo.bvh").read().splitlines()[1]
    'ROOT Hips'
    """
    fps, scale = check_export(timeline, fps=fps, height_m=height_m, kind="bvh")
    joint_names(timeline.puppet, names)  # before the sampling
    doc = bvh_document(timeline.puppet, sample_for_export(timeline, fps), scale=scale, names=names)
    atomic_write_text(path, format_bvh(doc))
    return doc.motion.shape[0]
