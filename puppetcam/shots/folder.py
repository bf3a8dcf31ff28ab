"""A shot folder on disk: which files are shots of which held pose, and which camera took them.

Three layouts are read, tried in this order:

* a manifest ``shots.json`` (``"format": "puppetcam.shots"``, version 1) listing the held poses, each with its
  shots (an image file, or a frame of a video: ``{"file": "take.avi", "frame": 212}``), the camera of each shot
  and the cameras' calibration files, all paths relative to the folder (the bundled ``sample_videos/shots``);
* subfolders of images: one held pose per subfolder (sorted by name), its images the shots;
* images in the folder itself: one held pose (what ``puppetcam synth --shots`` writes).

Only names and paths here (no image is read): :mod:`puppetcam.pipeline.shot_keys` detects and solves them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..fields import FieldReader
from .shotset import MAX_FRAME_INDEX, MAX_PATH, MAX_SHOTS

MANIFEST_NAME = "shots.json"
MANIFEST_FORMAT = "puppetcam.shots"
MANIFEST_VERSION = 1
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
MAX_POSES = 1000
DEFAULT_CAMERA = "cam0"


@dataclass(frozen=True)
class ShotFile:
    """One shot on disk: ``path`` relative to the folder (or absolute), ``frame`` its index in a video (0 for
    an image), ``camera`` the id of the camera that took it."""

    path: str
    frame: int = 0
    camera: str = DEFAULT_CAMERA


@dataclass(frozen=True)
class HeldPose:
    """One held pose: its ``name`` and its ``shots`` (ShotFile values, in the order taken)."""

    name: str
    shots: tuple


@dataclass(frozen=True)
class ShotFolder:
    """A folder of shots: ``folder`` (absolute), ``poses`` (HeldPose values, in key order), ``calibrations``
    ({camera id: calibration path relative to the folder, or None}, in camera order), ``layout`` ("manifest",
    "subfolders" or "images")."""

    folder: Path
    poses: tuple
    calibrations: dict
    layout: str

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
    doc = read_versioned_json(path, MANIFEST_FORMAT, MANIFEST_VERSION, what="shot manifest")
    r = FieldReader(path)
    r.known(doc, {"format", "version", "cameras", "poses", "note"})
    calibrations = {}
    for n, c in enumerate(r.list(doc, "cameras", "", default=[], max_len=64)):
        w = f"cameras[{n}]"
        r.object(c, None, w)
        r.known(c, {"id", "calibration"}, w)
        cid = r.string(c, "id", w, nonempty=True, max_len=200)
        if cid in calibrations:
            raise r.fail(f"{w}.id", f"camera {cid!r} is listed twice")
        calibrations[cid] = r.string(c, "calibration", w, default=None, nonempty=True, max_len=MAX_PATH)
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
        shots = []
        for m, s in enumerate(r.list(p, "shots", w, min_len=1, max_len=MAX_SHOTS)):
            sw = f"{w}.shots[{m}]"
            r.object(s, None, sw)
            r.known(s, {"file", "frame", "camera"}, sw)
            camera = r.string(s, "camera", sw, default=first, nonempty=True, max_len=200)
            if calibrations and camera not in calibrations:
                raise r.fail(f"{sw}.camera", f"{camera!r} is not one of the cameras listed ({', '.join(calibrations)})")
            shots.append(ShotFile(r.string(s, "file", sw, nonempty=True, max_len=MAX_PATH),
                                  r.integer(s, "frame", sw, default=0, lo=0, hi=MAX_FRAME_INDEX), camera))
        poses.append(HeldPose(name, tuple(shots)))
    if not calibrations:
        calibrations = {c: None for p in poses for c in dict.fromkeys(s.camera for s in p.shots)}
    return ShotFolder(path.parent, tuple(poses), calibrations, "manifest")


def manifest_document(poses, calibrations, *, note="") -> dict:
    """The ``shots.json`` document for ``poses`` (HeldPose values) and ``calibrations`` ({camera id: path or
    None}); paths as given (relative to the folder)."""
    doc = {"format": MANIFEST_FORMAT, "version": MANIFEST_VERSION}
    if note:
        doc["note"] = note
    doc["cameras"] = [{"id": cid} if path is None else {"id": cid, "calibration": path}
                      for cid, path in calibrations.items()]
    doc["poses"] = [{"name": p.name, "shots": [{"file": s.path, "camera": s.camera} if not s.frame else
                                               {"file": s.path, "frame": s.frame, "camera": s.camera}
                                               for s in p.shots]} for p in poses]
    return doc
