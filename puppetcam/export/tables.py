"""Per-frame tables for analysis: joint angles and world joint positions, as JSON and as CSV.

Both come from the same :class:`FrameTable` (the file-shaped intermediate). Angles are each DOF of the puppet in
degrees: a ball joint's three Euler angles in its own sequence (the solution nearer its limits), a hinge's angle.
Positions are each joint's centre in the world frame (y up), metres of the puppet times the export scale.

JSON: ``{"format": "puppetcam.frames", "version": 1, "puppet", "fps", "scale", "joints", "dofs",
"frames": [{"frame", "time_s", "angles_deg": [...], "root": {"q_wxyz", "t_m"}, "positions_m": {joint: [x, y, z]}}]}``.
CSV: one row per frame, columns ``frame, time_s``, then ``<dof>_deg`` for every DOF (e.g. ``l_shoulder.z_deg``,
``l_elbow_deg``), then ``<joint>.x_m, <joint>.y_m, <joint>.z_m`` for every joint.

A value that is not finite is refused with a ValueError naming the column and the time, before anything is written
(JSON has no NaN, and a CSV of ``inf`` helps nobody); fps, height_m and the frame count are bounded as
:mod:`puppetcam.export.common` says.
"""

from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import dataclass

import numpy as np

from ..fileio import atomic_write_text
from ..model.kinematics import angles_from_pose
from ..model.puppet import Puppet
from ..timeline import Samples, Timeline
from .common import DEFAULT_FPS, check_export, check_finite, sample_for_export

FORMAT = "puppetcam.frames"
VERSION = 1


def dof_names(puppet: Puppet):
    """Names of the DOFs in angle-vector order: ``joint.axis`` for ball joints (Euler sequence order), the joint's
    name for hinges."""
    names = []
    for j in puppet.joints:
        if j.dof == "ball":
            names += [f"{j.name}.{axis.lower()}" for axis in j.euler]
        elif j.dof == "hinge":
            names.append(j.name)
    return names


@dataclass(frozen=True)
class FrameTable:
    """times (F,); angles_deg (F, D); positions (F, N, 3); root_q_wxyz (F, 4); root_t (F, 3) scaled."""

    puppet: Puppet
    fps: float
    scale: float
    times: np.ndarray
    angles_deg: np.ndarray
    positions: np.ndarray
    root_q_wxyz: np.ndarray
    root_t: np.ndarray


def column_names(puppet: Puppet):
    """The names of a frame's numbers in CSV column order (after frame and time_s), then the root's placement."""
    return ([f"{d}_deg" for d in dof_names(puppet)] + [f"{n}.{a}_m" for n in puppet.joint_names for a in "xyz"]
            + [f"root.q_{a}" for a in "wxyz"] + [f"root.t_{a}_m" for a in "xyz"])


def frame_table(puppet: Puppet, samples: Samples, *, scale=1.0) -> FrameTable:
    """The table of ``samples`` (ValueError naming the column and time of a value that is not finite)."""
    F = len(samples)
    with np.errstate(over="ignore", invalid="ignore"):  # a scale too large: refused by name just below
        angles = np.degrees(np.array([angles_from_pose(puppet, samples.pose(f)) for f in range(F)]))
        _, positions = samples.joint_world(puppet, scale=scale)
        root_t = samples.root_t_m * scale
    angles = angles.reshape(F, -1)
    check_finite(np.concatenate([angles, positions.reshape(F, -1), samples.root_q_wxyz, root_t], axis=1),
                 what="frame table", times_s=samples.times, columns=column_names(puppet))
    return FrameTable(puppet, samples.fps, scale, samples.times, angles, positions, samples.root_q_wxyz, root_t)


def table_json(table: FrameTable) -> str:
    names = table.puppet.joint_names
    head = {"format": FORMAT, "version": VERSION, "puppet": table.puppet.name, "fps": table.fps,
            "scale": table.scale, "units": {"angles": "degrees", "positions": "metres of the puppet times scale"},
            "world": "y up; see puppetcam.timeline.keyframe", "joints": list(names), "dofs": dof_names(table.puppet)}
    frames = []
    for f, t in enumerate(table.times):
        frames.append(json.dumps({
            "frame": f, "time_s": float(t), "angles_deg": [float(v) for v in table.angles_deg[f]],
            "root": {"q_wxyz": [float(v) for v in table.root_q_wxyz[f]], "t_m": [float(v) for v in table.root_t[f]]},
            "positions_m": {n: [float(v) for v in table.positions[f, i]] for i, n in enumerate(names)}},
            allow_nan=False))
    text = json.dumps(head, indent=1, allow_nan=False)[:-2]
    return text + ',\n "frames": [\n  ' + ",\n  ".join(frames) + "\n ]\n}\n"


def table_csv(table: FrameTable) -> str:
    names = table.puppet.joint_names
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["frame", "time_s"] + [f"{d}_deg" for d in dof_names(table.puppet)]
               + [f"{n}.{a}_m" for n in names for a in "xyz"])
    for f, t in enumerate(table.times):
        w.writerow([f, repr(float(t))] + [repr(float(v)) for v in table.angles_deg[f]]
                   + [repr(float(v)) for v in table.positions[f].ravel()])
    return out.getvalue()


def _table(timeline, fps, height_m, kind):
    fps, scale = check_export(timeline, fps=fps, height_m=height_m, kind=kind)
    return frame_table(timeline.puppet, sample_for_export(timeline, fps), scale=scale)


def write_json(path: str | os.PathLike, timeline: Timeline, *, fps: float = DEFAULT_FPS,
               height_m: float | None = None) -> int:
    """Write the per-frame table (every degree of freedom and the root, sampled at ``fps``) as JSON, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    timeline : Timeline
        The keys to sample.
    fps : float, default 30
        Rows per second.
    height_m : float, optional
        Scale positions to this standing height in metres (default: the puppet's own size).

    Returns
    -------
    int
        The number of frames written.

    Raises
    ------
    ValueError
        Before anything is written, for an fps, height_m or frame count out of bounds
        (:mod:`puppetcam.export.common`) or a value that is not finite.

    Examples
    --------
    >>> import puppetcam
    >>> from puppetcam.model import rest_pose
    >>> from puppetcam.timeline import keyframe_from_pose
    >>> puppet = puppetcam.default_puppet()
    >>> timeline = puppetcam.Timeline(puppet, [keyframe_from_pose(0.0, rest_pose(puppet)),
    ...                                        keyframe_from_pose(1.0, rest_pose(puppet))])
    >>> puppetcam.export.write_json("rest.json", timeline, fps=10)
    11
    >>> import json
    >>> table = json.load(open("rest.json"))
    >>> table["format"], len(table["frames"])
    ('puppetcam.frames', 11)
    """
    table = _table(timeline, fps, height_m, "json")
    atomic_write_text(path, table_json(table))
    return len(table.times)


def write_csv(path: str | os.PathLike, timeline: Timeline, *, fps: float = DEFAULT_FPS,
              height_m: float | None = None) -> int:
    """Write the per-frame table as CSV, atomically: one row per frame, the columns of :func:`column_names`.

    Parameters and errors as :func:`write_json`.

    Returns
    -------
    int
        The number of frames written.

    Examples
    --------
    >>> import puppetcam
    >>> from puppetcam.model import rest_pose
    >>> from puppetcam.timeline import keyframe_from_pose
    >>> puppet = puppetcam.default_puppet()
    >>> timeline = puppetcam.Timeline(puppet, [keyframe_from_pose(0.0, rest_pose(puppet)),
    ...                                        keyframe_from_pose(1.0, rest_pose(puppet))])
    >>> puppetcam.export.write_csv("rest.csv", timeline, fps=10)
    11
    >>> open("rest.csv").readline().split(",")[:2]
    ['frame', 'time_s']
    """
    table = _table(timeline, fps, height_m, "csv")
    atomic_write_text(path, table_csv(table))
    return len(table.times)
