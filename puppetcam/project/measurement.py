"""Using a measured puppet and cameras in a project, as one undoable edit.

A measurement of the puppet from itself (:mod:`puppetcam.selfcal`) gives the figure's bone lengths and marker
offsets, each camera's intrinsics and the rig. :class:`UseMeasurement` puts them in the project (the puppet, the
cameras with their pose in the rig and the calibration files they were saved to, the rig's reference camera) and
replaces the keys that were solved again with them, in one do/undo command: undo gives the project back exactly
as it was, keys included. The app wraps it in a ``QUndoCommand`` (app/undo.py).
"""

from __future__ import annotations

import numpy as np

from ..model.camera import Intrinsics
from ..model.puppet import Puppet
from ..timeline.commands import checked_replacements, replacement_edit
from .document import CameraEntry, Project


def measured_cameras(project: Project, camera_ids, intrinsics, R_cam_from_rig, t_cam_from_rig, files=None):
    """The project's cameras with the measured ones put in: ``camera_ids`` (C,) their ids, ``intrinsics`` C
    Intrinsics, ``R_cam_from_rig`` (C, 3, 3) and ``t_cam_from_rig`` (C, 3) metres (camera 0's frame is the
    rig's), ``files`` C intrinsics YAML paths or None. Cameras of the project not measured are kept as they are
    (without a rig pose: they are not in the measured rig); measured ids not in the project are added."""
    ids = list(camera_ids)
    if len(ids) != len(intrinsics) or len(set(ids)) != len(ids):
        raise ValueError(f"camera_ids must name each of the {len(intrinsics)} cameras once, got {ids}")
    files = list(files) if files is not None else [None] * len(ids)
    measured = {}
    for c, cid in enumerate(ids):
        if not isinstance(intrinsics[c], Intrinsics):
            raise ValueError(f"{cid}: intrinsics must be an Intrinsics")
        measured[cid] = CameraEntry(cid, intrinsics[c], np.asarray(R_cam_from_rig[c], dtype=float),
                                    np.asarray(t_cam_from_rig[c], dtype=float),
                                    None if files[c] is None else str(files[c]))
    out = [measured.pop(c.camera_id) if c.camera_id in measured
           else CameraEntry(c.camera_id, c.intrinsics, None, None, c.calibration_file) for c in project.cameras]
    out += [measured[cid] for cid in ids if cid in measured]
    return tuple(out)


class UseMeasurement:
    """The project takes ``puppet`` (the same joints as its own), ``cameras`` (CameraEntry values, see
    :func:`measured_cameras`) with ``rig_reference`` (a camera id or None), and the keys of ``resolved``
    ({key time in seconds: the Keyframe solved again}) in place of the keys at those times.

    ``do`` checks everything before it changes anything (ValueError naming the problem); ``undo`` restores the
    puppet, cameras, rig reference and keys exactly.
    """

    kind = "measurement"

    def __init__(self, puppet: Puppet, cameras, rig_reference=None, resolved=None):
        if not isinstance(puppet, Puppet):
            raise ValueError(f"puppet must be a Puppet, got {type(puppet).__name__}")
        self.puppet = puppet
        self.cameras = tuple(cameras)
        self.rig_reference = rig_reference
        self.resolved = checked_replacements(resolved)
        n = len(self.resolved)
        self.text = f"use measured puppet {puppet.name}" + (f", {n} key{'s' if n != 1 else ''} re-solved" if n else "")
        self._before = None

    def _key_edit(self, project):
        return replacement_edit(project.timeline, self.resolved)

    def do(self, project: Project):
        ids = [c.camera_id for c in self.cameras]
        if self.rig_reference is not None and self.rig_reference not in ids:
            raise ValueError(f"rig_reference {self.rig_reference!r} is not one of the cameras {ids}")
        edit = self._key_edit(project)
        project.timeline.check_edit(edit)
        before = (project.puppet, project.cameras, project.rig_reference, edit)
        project.set_puppet(self.puppet)  # checks the joints before changing anything
        try:
            project.cameras = self.cameras
        except ValueError:
            project.set_puppet(before[0])
            raise
        project.rig_reference = self.rig_reference
        if edit.removed:
            project.timeline.apply(edit, kind="replace", text=self.text)
        self._before = before

    def undo(self, project: Project):
        if self._before is None:
            raise ValueError(f"cannot undo {self.text!r}: it was never done")
        puppet, cameras, rig_reference, edit = self._before
        if edit.removed:
            project.timeline.apply(edit.inverse(), kind="replace", text=self.text, undo=True)
        project.rig_reference = rig_reference
        project.cameras = cameras
        project.set_puppet(puppet)
        self._before = None
