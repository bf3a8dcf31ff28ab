"""Writing a measurement's files, all or none (Qt-free): the measured puppet (puppet file version 2, with its
marker offsets), each camera's intrinsics (OpenCV YAML) and the rig (``puppetcam.rig`` JSON).

Every text is built first (a value the formats refuse stops it there), then each is written to a temporary file
beside its target, and only when all are written are they moved over the targets (the previous files set aside
first and put back if a move fails): a failed save leaves the previous puppet and calibration files as they were.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from puppetcam.calibration.rig_file import RigCalibration, RigCamera, rig_document
from puppetcam.calibration.yaml_io import intrinsics_yaml
from puppetcam.fileio import atomic_write_text
from puppetcam.model.puppet_writer import puppet_to_dict, puppet_toml


@dataclass(frozen=True)
class MeasurementFiles:
    """Where a measurement goes: ``puppet`` (.toml), ``intrinsics`` (one .yaml per camera, in camera order) and
    ``rig`` (.json, None with one camera)."""

    puppet: Path
    intrinsics: tuple
    rig: Path | None

    @property
    def all(self):
        return (self.puppet, *self.intrinsics) + ((self.rig,) if self.rig is not None else ())


def files_beside(puppet_path, camera_ids) -> MeasurementFiles:
    """The files of a measurement saved as ``puppet_path``: ``<stem>.<camera>.calib.yaml`` per camera and
    ``<stem>.rig.json`` beside it."""
    p = Path(puppet_path)
    if p.suffix.lower() != ".toml":
        p = p.with_name(p.name + ".toml")
    stem = p.name[:-len(".toml")]
    cams = tuple(p.with_name(f"{stem}.{cid}.calib.yaml") for cid in camera_ids)
    return MeasurementFiles(p, cams, p.with_name(f"{stem}.rig.json") if len(cams) > 1 else None)


def rig_of(result, camera_ids) -> RigCalibration:
    """The measured rig as a RigCalibration (camera 0's frame is the rig's)."""
    cams = tuple(RigCamera(cid, result.R_rig[c], result.t_rig[c], result.cameras[c], rms_px=result.rms_px,
                           observations=result.n_pose_sets) for c, cid in enumerate(camera_ids))
    return RigCalibration(camera_ids[0], cams, rms_px=result.rms_px, sets=result.n_pose_sets)


def write_measurement(result, camera_ids, files: MeasurementFiles):
    """Write ``result`` (a SelfcalResult) to ``files``, all or none. OSError / ValueError when it cannot; then
    no target has changed."""
    camera_ids = tuple(camera_ids)
    if len(files.intrinsics) != len(camera_ids) or len(result.cameras) != len(camera_ids):
        raise ValueError(f"need one intrinsics file per camera ({len(camera_ids)}), got {len(files.intrinsics)}")
    texts = [(files.puppet, puppet_toml(puppet_to_dict(result.puppet)))]
    for cid, cam, path in zip(camera_ids, result.cameras, files.intrinsics):
        if Path(path).suffix.lower() not in (".yaml", ".yml"):
            raise ValueError(f"{path}: an intrinsics file must end in .yaml or .yml")
        texts.append((Path(path), intrinsics_yaml(cam, rms_px=result.rms_px, camera_name=cid,
                                                  views=result.n_pose_sets)))
    if files.rig is not None:
        texts.append((files.rig, json.dumps(rig_document(rig_of(result, camera_ids)), indent=2,
                                            allow_nan=False) + "\n"))
    if len({p.resolve() for p, _ in texts}) != len(texts):
        raise ValueError("two of the measurement's files have the same name")
    for path, _ in texts:
        if path.is_dir():
            raise ValueError(f"{path} is a folder, not a file: choose another name")
    staged = []
    try:
        for path, text in texts:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(path.name + ".saving")
            atomic_write_text(tmp, text)
            staged.append((tmp, path))
    except BaseException:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
        raise
    _commit(staged)
    return files


def _commit(staged):
    """Move the staged files over their targets; when one move fails, put every target back as it was."""
    kept, moved = [], []
    try:
        for _, path in staged:
            if path.exists():
                old = path.with_name(path.name + ".previous")
                os.replace(path, old)
                kept.append((old, path))
        for tmp, path in staged:
            os.replace(tmp, path)
            moved.append(path)
    except BaseException:
        for path in moved:
            path.unlink(missing_ok=True)
        for old, path in kept:
            os.replace(old, path)
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
        raise
    for old, _ in kept:
        old.unlink(missing_ok=True)
