"""The session manifest, ``session.json``: its values (:class:`Session`, :class:`SessionCamera`), writing it, and a
reader that checks every field's type, range and finiteness.

Any manifest, however damaged, either loads as a :class:`Session` whose every number is finite and in range, or
raises :class:`~puppetcam.FileFormatError` naming the file and the field (``cameras[1].timestamps_s[7]``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path, PurePosixPath, PureWindowsPath

import numpy as np

from .. import FileFormatError
from ..fileio import read_json, require_field

SESSION_FORMAT = "puppetcam.session"
SESSION_VERSION = 1
MANIFEST_NAME = "session.json"
CODECS = {"mjpg": "MJPG", "ffv1": "FFV1"}
CAMERA_STATES = ("ok", "disconnected", "lost", "ended")

MAX_MANIFEST_BYTES = 512 * 2**20  # ~40 M timestamps: days of four cameras at 60 fps
MAX_CAMERAS = 64
MAX_SIZE_PX = 1 << 16
MAX_FPS = 1000.0
MAX_TIME_S = 1e7  # timestamps are seconds from the session start: 115 days is not a recording
MAX_TEXT = 4096  # longest free-text field (source, reason)


@dataclass(frozen=True)
class SessionCamera:
    """One camera of a session. timestamps_s : ndarray, shape (S,), seconds from the session start per set,
    NaN where the camera had no frame. Paths are absolute (resolved against the session folder)."""

    camera_id: str
    video: Path
    width: int
    height: int
    fps: float
    source: str
    calibration: Path | None
    timestamps_s: np.ndarray
    state: str = "ok"
    reason: str = ""

    @property
    def frames(self):
        return int(np.count_nonzero(np.isfinite(self.timestamps_s)))

    @property
    def size(self):
        """(width, height), the order OpenCV uses for sizes."""
        return (int(self.width), int(self.height))

    def frame_of_set(self):
        """ndarray, shape (S,), int: the video frame index for each set, -1 where the camera had none."""
        present = np.isfinite(self.timestamps_s)
        out = np.full(self.timestamps_s.shape, -1, dtype=np.int64)
        out[present] = np.arange(int(present.sum()))
        return out


@dataclass(frozen=True)
class Session:
    """A recorded session. complete : the recorder closed it cleanly. recovered : it was rebuilt from the videos
    and timestamp files left by a recorder that did not finish (see :func:`recover_session`)."""

    folder: Path
    fps: float
    codec: str
    complete: bool
    created_utc: str
    cameras: tuple
    recovered: bool = False

    @property
    def sets(self):
        return len(self.cameras[0].timestamps_s) if self.cameras else 0

    @property
    def camera_ids(self):
        return tuple(c.camera_id for c in self.cameras)

    def camera(self, camera_id):
        for cam in self.cameras:
            if cam.camera_id == camera_id:
                return cam
        raise KeyError(f"{self.folder}: no camera {camera_id!r}; cameras are {self.camera_ids}")


def manifest_document(*, fps, codec, complete, created_utc, cameras, sets, recovered=False):
    """The manifest as a JSON-ready dict. ``cameras``: dicts with id, source, video, width, height, fps,
    calibration, timestamps_s (list with None), state, reason, dropped, reconnects, timestamps_file."""
    doc = {
        "format": SESSION_FORMAT,
        "version": SESSION_VERSION,
        "complete": bool(complete),
        "created_utc": created_utc,
        "codec": codec,
        "fps": float(fps),
        "sets": int(sets),
        "cameras": cameras,
    }
    if recovered:
        doc["recovered"] = True
    return doc


def dumps_manifest(document):
    """JSON text of a manifest: indented, with each timestamp list on one line."""
    doc = dict(document)
    cams = []
    compact = {}
    for i, cam in enumerate(doc["cameras"]):
        cam = dict(cam)
        key = f"@@timestamps{i}@@"
        compact[json.dumps(key)] = json.dumps(
            [None if t is None else round(float(t), 6) for t in cam["timestamps_s"]], separators=(",", ":"))
        cam["timestamps_s"] = key
        cams.append(cam)
    doc["cameras"] = cams
    text = json.dumps(doc, indent=2, allow_nan=False)
    for key, value in compact.items():
        text = text.replace(key, value, 1)
    return text + "\n"


# -- reading ------------------------------------------------------------------------------------------------------
def read_manifest(path):
    """The manifest's JSON object, its format and version checked. FileFormatError names the file (and the line
    of broken JSON) for anything that is not a manifest: too large, not UTF-8, not JSON, nested too deeply."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise FileFormatError(path, "", "no such session manifest") from None
    if size > MAX_MANIFEST_BYTES:
        raise FileFormatError(path, "", f"is {size / 2**20:.0f} MB, more than a manifest can be "
                                        f"({MAX_MANIFEST_BYTES // 2**20} MB)")
    try:
        doc = read_json(path, what="session manifest")
    except FileFormatError:
        raise
    except RecursionError:
        raise FileFormatError(path, "", "not a session manifest (JSON nested too deeply)") from None
    except ValueError as exc:  # e.g. an integer too long to convert (Python's 4300-digit limit)
        raise FileFormatError(path, "", f"not valid JSON: {str(exc)[:80]}") from None
    if not isinstance(doc, dict):
        raise FileFormatError(path, "", f"expected a JSON object, got {type(doc).__name__}")
    fmt = doc.get("format")
    if fmt != SESSION_FORMAT:
        raise FileFormatError(path, "format", f"expected {SESSION_FORMAT!r}, got {_show(fmt)}")
    version = doc.get("version")
    if isinstance(version, bool) or not isinstance(version, int) or version != SESSION_VERSION:
        newer = " (written by a newer puppetcam: upgrade)" if _is_int(version) and version > SESSION_VERSION else ""
        raise FileFormatError(path, "version", f"unsupported version {_show(version)} (this puppetcam reads "
                                               f"version {SESSION_VERSION}){newer}")
    return doc


def parse_manifest(path, doc):
    """A :class:`Session` from the manifest ``doc`` (read from ``path`` by :func:`read_manifest`)."""
    path = Path(path)
    folder = path.parent
    f = _Fields(path)
    fps = f.number(doc, "fps", "", lo=0.0, hi=MAX_FPS, open_lo=True)
    sets = f.integer(doc, "sets", "", lo=0, hi=MAX_MANIFEST_BYTES)
    complete = f.boolean(doc, "complete", "", default=False)
    recovered = f.boolean(doc, "recovered", "", default=False)
    codec = f.text(doc, "codec", "", default="")
    created = f.text(doc, "created_utc", "", default="")
    raw_cams = require_field(path, doc, "cameras", list)
    if not raw_cams:
        raise FileFormatError(path, "cameras", "no cameras")
    if len(raw_cams) > MAX_CAMERAS:
        raise FileFormatError(path, "cameras", f"{len(raw_cams)} cameras, more than {MAX_CAMERAS}")
    cameras = [_camera(f, folder, cam, i, sets) for i, cam in enumerate(raw_cams)]
    ids = [c.camera_id for c in cameras]
    if len(set(ids)) != len(ids):
        raise FileFormatError(path, "cameras", f"camera ids repeat: {ids}")
    return Session(folder=folder, fps=fps, codec=codec, complete=complete, created_utc=created,
                   cameras=tuple(cameras), recovered=recovered)


def _camera(f, folder, cam, i, sets):
    where = f"cameras[{i}]."
    if not isinstance(cam, dict):
        raise FileFormatError(f.path, f"cameras[{i}]", f"expected an object, got {_show(cam)}")
    cid = f.text(cam, "id", where, nonempty=True)
    if not cid.isprintable() or len(cid) > 64:
        raise FileFormatError(f.path, f"{where}id", f"expected a short printable name, got {_show(cid)}")
    video = f.filename(cam, "video", where)
    calib = f.filename(cam, "calibration", where, nullable=True)
    f.filename(cam, "timestamps_file", where, nullable=True)
    state = f.text(cam, "state", where, default="ok")
    if state not in CAMERA_STATES:
        raise FileFormatError(f.path, f"{where}state", f"expected one of {CAMERA_STATES}, got {_show(state)}")
    for key in ("frames", "dropped", "reconnects"):
        f.integer(cam, key, where, lo=0, hi=MAX_MANIFEST_BYTES, default=0)
    f.number(cam, "source_fps", where, lo=0.0, hi=1e6, nullable=True, default=None)
    f.text(cam, "source_fourcc", where, default="")
    return SessionCamera(
        camera_id=cid, video=folder / video,
        width=f.integer(cam, "width", where, lo=1, hi=MAX_SIZE_PX),
        height=f.integer(cam, "height", where, lo=1, hi=MAX_SIZE_PX),
        fps=f.number(cam, "fps", where, lo=0.0, hi=MAX_FPS, open_lo=True),
        source=f.text(cam, "source", where, default=""),
        calibration=None if calib is None else folder / calib,
        timestamps_s=f.timestamps(cam, where, sets),
        state=state, reason=f.text(cam, "reason", where, default=""),
    )


_MISSING = object()


def _is_int(value):
    return isinstance(value, int) and not isinstance(value, bool)


def _show(value):
    """A value for a message: short, one line."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class _Fields:
    """Typed, range-checked fields of one manifest; every failure is a FileFormatError naming the field."""

    def __init__(self, path):
        self.path = path

    def _get(self, mapping, key, where, default):
        if key in mapping:
            return mapping[key]
        if default is _MISSING:
            raise FileFormatError(self.path, f"{where}{key}", "missing")
        return default

    def _bad(self, where, key, problem):
        return FileFormatError(self.path, f"{where}{key}", problem)

    def integer(self, mapping, key, where, *, lo, hi, default=_MISSING):
        value = self._get(mapping, key, where, default)
        if value is default and default is not _MISSING:
            return value
        if not _is_int(value):
            raise self._bad(where, key, f"expected a whole number, got {_show(value)}")
        if not lo <= value <= hi:
            raise self._bad(where, key, f"must be between {lo} and {hi}, got {_show(value)}")
        return int(value)

    def number(self, mapping, key, where, *, lo, hi, open_lo=False, nullable=False, default=_MISSING):
        value = self._get(mapping, key, where, default)
        if (value is default and default is not _MISSING) or (value is None and nullable):
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self._bad(where, key, f"expected a number, got {_show(value)}")
        try:
            value = float(value)
        except OverflowError:
            raise self._bad(where, key, f"number too large: {_show(value)}") from None
        if not math.isfinite(value):
            raise self._bad(where, key, f"must be finite, got {value}")
        if value < lo or (open_lo and value == lo) or value > hi:
            low = f"> {lo:g}" if open_lo else f">= {lo:g}"
            raise self._bad(where, key, f"must be {low} and <= {hi:g}, got {value:g}")
        return value

    def boolean(self, mapping, key, where, *, default=_MISSING):
        value = self._get(mapping, key, where, default)
        if not isinstance(value, bool):
            raise self._bad(where, key, f"expected true or false, got {_show(value)}")
        return value

    def text(self, mapping, key, where, *, default=_MISSING, nonempty=False):
        value = self._get(mapping, key, where, default)
        if not isinstance(value, str):
            raise self._bad(where, key, f"expected a string, got {_show(value)}")
        if nonempty and not value:
            raise self._bad(where, key, "must not be empty")
        if len(value) > MAX_TEXT or "\x00" in value:
            raise self._bad(where, key, f"not a plausible text ({len(value)} characters)")
        return value

    def filename(self, mapping, key, where, *, nullable=False):
        """A file inside the session folder, as a relative path (no drive, no root, no ``..``)."""
        value = self._get(mapping, key, where, None if nullable else _MISSING)
        if value is None and nullable:
            return None
        if not isinstance(value, str) or not value or len(value) > MAX_TEXT or "\x00" in value:
            raise self._bad(where, key, f"expected a file name, got {_show(value)}")
        for pure in (PurePosixPath(value), PureWindowsPath(value)):
            if pure.is_absolute() or pure.anchor or ".." in pure.parts or value.strip() in (".", ""):
                raise self._bad(where, key, f"must name a file inside the session folder, got {_show(value)}")
        return value

    def timestamps(self, cam, where, sets):
        key = "timestamps_s"
        stamps = self._get(cam, key, where, _MISSING)
        if not isinstance(stamps, list):
            raise self._bad(where, key, f"expected a list of numbers or null, got {_show(stamps)}")
        if len(stamps) != sets:
            raise self._bad(where, key, f"has {len(stamps)} entries, 'sets' is {sets}")
        out = np.full(len(stamps), math.nan)
        last = -math.inf
        for k, t in enumerate(stamps):
            if t is None:
                continue
            if isinstance(t, bool) or not isinstance(t, (int, float)):
                raise self._bad(where, f"{key}[{k}]", f"expected a number or null, got {_show(t)}")
            try:
                t = float(t)
            except OverflowError:
                raise self._bad(where, f"{key}[{k}]", "number too large") from None
            if not math.isfinite(t) or abs(t) > MAX_TIME_S:
                raise self._bad(where, f"{key}[{k}]", f"must be a finite time within {MAX_TIME_S:g} s, got {t}")
            if t < last:
                raise self._bad(where, f"{key}[{k}]", f"goes back in time ({t:g} s after {last:g} s)")
            out[k] = last = t
        return out
