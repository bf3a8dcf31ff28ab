"""A shot folder on disk: which files are shots of which held pose, and which camera took them.

Three layouts are read, tried in this order:

* a manifest ``shots.json`` (``"format": "puppetcam.shots"``, version 1 or 2) listing the held poses, each with
  its shots (an image file, or a frame of a video: ``{"file": "take.avi", "frame": 212}``), the camera of each
  shot and the cameras' calibration files, all paths relative to the folder (the bundled ``sample_videos/shots``);
  version 2 adds a locked rig: a camera's ``R_cam_from_rig`` and ``t_cam_from_rig``, and a shot's ``moment``
  (shots of rig cameras with one moment were taken together, see :mod:`puppetcam.shots.rig`);
* subfolders of images: one held pose per subfolder (sorted by name), its images the shots;
* images in the folder itself: one held pose (what ``puppetcam synth --shots`` writes).

Only names and paths here (no image is read): :mod:`puppetcam.pipeline.shot_keys` detects and solves them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..fields import FieldReader
from .shotset import MAX_FRAME_INDEX, MAX_PATH, MAX_SHOTS

MANIFEST_NAME = "shots.json"
MANIFEST_FORMAT = "puppetcam.shots"
MANIFEST_VERSION = 2
MANIFEST_READS = (1, 2)
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
MAX_POSES = 1000
MAX_RIG_M = 1e4  # a camera 10 km from the rig's reference is no rig
DEFAULT_CAMERA = "cam0"


@dataclass(frozen=True)
class ShotFile:
    """One shot on disk: ``path`` relative to the folder (or absolute), ``frame`` its index in a video (0 for
    an image), ``camera`` the id of the camera that took it, ``moment`` the label it shares with the shots taken
    at the same instant (None: its own)."""

    path: str
    frame: int = 0
    camera: str = DEFAULT_CAMERA
    moment: str | None = None


@dataclass(frozen=True)
class HeldPose:
    """One held pose: its ``name`` and its ``shots`` (ShotFile values, in the order taken)."""

    name: str
    shots: tuple


@dataclass(frozen=True)
class ShotFolder:
    """A folder of shots: ``folder`` (absolute), ``poses`` (HeldPose values, in key order), ``calibrations``
    ({camera id: calibration path relative to the folder, or None}, in camera order), ``layout`` ("manifest",
    "subfolders" or "images"), ``rig_poses`` ({camera id: (R_cam_from_rig (3, 3), t_cam_from_rig (3,))} of the
    cameras of a locked rig; empty: none)."""

    folder: Path
    poses: tuple
    calibrations: dict
    layout: str
    rig_poses: dict = None

    def __post_init__(self):
        if self.rig_poses is None:
            object.__setattr__(self, "rig_poses", {})

    @property
    def rig(self):
        """The :class:`~puppetcam.shots.ShotRig` of ``rig_poses``, or None when fewer than two cameras have one."""
        if len(self.rig_poses) < 2:
            return None
        from ..model.views import Rig
        from .rig import ShotRig

        ids = tuple(self.rig_poses)
        return ShotRig(ids, Rig(np.stack([self.rig_poses[c][0] for c in ids]),
                                np.stack([self.rig_poses[c][1] for c in ids])))

    @property
    def camera_ids(self):
        return tuple(self.calibrations)

    @property
    def n_shots(self):
        return sum(len(p.shots) for p in self.poses)

    def path_of(self, shot: ShotFile) -> Path:
        """The file of ``shot`` (relative paths are the folder's)."""
        p = Path(shot.path)
        return p if p.is_absolute() else self.folder / p


def _images(folder: Path):
    return sorted(p.name for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)


def load_shot_folder(path) -> ShotFolder:
    """The shots of ``path`` in one of the three layouts (see the module docstring).

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist.
    ValueError
        ``path`` is not a folder, or holds no manifest and no images (not a shot set), or a pose has more than
        MAX_SHOTS shots; a malformed manifest raises a FileFormatError naming the file and the field.
    """
    folder = Path(path).absolute()
    if not folder.exists():
        raise FileNotFoundError(f"{folder}: no such shot folder")
    if not folder.is_dir():
        raise ValueError(f"{folder}: not a folder; give a folder of shots (images, or {MANIFEST_NAME} naming them)")
    if (folder / MANIFEST_NAME).is_file():
        return read_manifest(folder / MANIFEST_NAME)
    here = _images(folder)
    subfolders = sorted(p for p in folder.iterdir() if p.is_dir() and _images(p))
    if not here and subfolders:
        poses = tuple(HeldPose(d.name, tuple(ShotFile(f"{d.name}/{n}") for n in _images(d))) for d in subfolders)
        layout = "subfolders"
    elif here:
        poses = (HeldPose(folder.name, tuple(ShotFile(n) for n in here)),)
        layout = "images"
    else:
        raise ValueError(f"{folder}: not a shot set: no {MANIFEST_NAME}, and no images "
                         f"({', '.join(IMAGE_SUFFIXES)}) in it or in its subfolders")
    for p in poses:
        if len(p.shots) > MAX_SHOTS:
            raise ValueError(f"{folder / p.name if layout == 'subfolders' else folder}: {len(p.shots)} images, "
                             f"more than the {MAX_SHOTS} shots one held pose may have")
    return ShotFolder(folder, poses, {DEFAULT_CAMERA: None}, layout)


def read_manifest(path) -> ShotFolder:
    """The ShotFolder a ``shots.json`` describes; FileFormatError names the file and the field."""
    from ..fileio import read_versioned_json

    path = Path(path).absolute()
    doc = read_versioned_json(path, MANIFEST_FORMAT, MANIFEST_READS, what="shot manifest")
    r = FieldReader(path)
    v2 = doc["version"] >= 2
    r.known(doc, {"format", "version", "cameras", "poses", "note"})
    calibrations, rig_poses = {}, {}
    for n, c in enumerate(r.list(doc, "cameras", "", default=[], max_len=64)):
        w = f"cameras[{n}]"
        r.object(c, None, w)
        r.known(c, {"id", "calibration"} | ({"R_cam_from_rig", "t_cam_from_rig"} if v2 else set()), w)
        cid = r.string(c, "id", w, nonempty=True, max_len=200)
        if cid in calibrations:
            raise r.fail(f"{w}.id", f"camera {cid!r} is listed twice")
        calibrations[cid] = r.string(c, "calibration", w, default=None, nonempty=True, max_len=MAX_PATH)
        if "R_cam_from_rig" in c or "t_cam_from_rig" in c:
            rig_poses[cid] = (r.rotation(c, "R_cam_from_rig", w),
                              r.array(c, "t_cam_from_rig", w, shape=(3,), lo=-MAX_RIG_M, hi=MAX_RIG_M))
    first = next(iter(calibrations), DEFAULT_CAMERA)
    poses, names = [], set()
    for n, p in enumerate(r.list(doc, "poses", "", min_len=1, max_len=MAX_POSES)):
        w = f"poses[{n}]"
        r.object(p, None, w)
        r.known(p, {"name", "shots"}, w)
        name = r.string(p, "name", w, default=f"pose{n + 1}", nonempty=True, max_len=200)
        if name in names:
            raise r.fail(f"{w}.name", f"pose {name!r} is listed twice")
        names.add(name)
        shots, taken = [], {}
        for m, s in enumerate(r.list(p, "shots", w, min_len=1, max_len=MAX_SHOTS)):
            sw = f"{w}.shots[{m}]"
            r.object(s, None, sw)
            r.known(s, {"file", "frame", "camera"} | ({"moment"} if v2 else set()), sw)
            camera = r.string(s, "camera", sw, default=first, nonempty=True, max_len=200)
            if calibrations and camera not in calibrations:
                raise r.fail(f"{sw}.camera", f"{camera!r} is not one of the cameras listed ({', '.join(calibrations)})")
            moment = r.string(s, "moment", sw, default=None, nonempty=True, max_len=200)
            if moment is not None and (camera, moment) in taken:
                raise r.fail(f"{sw}.moment", f"camera {camera!r} already took shot {taken[camera, moment] + 1} of "
                                             f"this pose at moment {moment!r}: a camera takes one frame at a time")
            if moment is not None:
                taken[camera, moment] = m
            shots.append(ShotFile(r.string(s, "file", sw, nonempty=True, max_len=MAX_PATH),
                                  r.integer(s, "frame", sw, default=0, lo=0, hi=MAX_FRAME_INDEX), camera, moment))
        poses.append(HeldPose(name, tuple(shots)))
    if not calibrations:
        calibrations = {c: None for p in poses for c in dict.fromkeys(s.camera for s in p.shots)}
    if len(rig_poses) == 1:
        raise r.fail(f"cameras[{list(calibrations).index(next(iter(rig_poses)))}].R_cam_from_rig",
                     "is the only camera with a pose in the rig: a locked rig needs two or more")
    return ShotFolder(path.parent, tuple(poses), calibrations, "manifest", rig_poses)


def manifest_document(poses, calibrations, *, note="", rig_poses=None) -> dict:
    """The ``shots.json`` document for ``poses`` (HeldPose values), ``calibrations`` ({camera id: path or
    None}) and ``rig_poses`` ({camera id: (R_cam_from_rig, t_cam_from_rig)}, optional); paths as given (relative
    to the folder). Version 1 unless a rig or a moment needs version 2 (older readers keep reading the rest)."""
    rig_poses = rig_poses or {}
    v2 = bool(rig_poses) or any(s.moment is not None for p in poses for s in p.shots)
    doc = {"format": MANIFEST_FORMAT, "version": 2 if v2 else 1}
    if note:
        doc["note"] = note
    cameras = []
    for cid, path in calibrations.items():
        cam = {"id": cid} if path is None else {"id": cid, "calibration": path}
        if cid in rig_poses:
            R, t = rig_poses[cid]
            cam.update(R_cam_from_rig=[[float(x) for x in row] for row in R], t_cam_from_rig=[float(x) for x in t])
        cameras.append(cam)
    doc["cameras"] = cameras

    def shot(s):
        out = {"file": s.path}
        if s.frame:
            out["frame"] = s.frame
        out["camera"] = s.camera
        if s.moment is not None:
            out["moment"] = s.moment
        return out
    doc["poses"] = [{"name": p.name, "shots": [shot(s) for s in p.shots]} for p in poses]
    return doc
