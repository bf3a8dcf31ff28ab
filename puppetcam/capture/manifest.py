"""The session manifest, ``session.json``: its values (:class:`Session`, :class:`SessionCamera`), writing it, and a
reader that checks every field's type, range and finiteness.

Any manifest, however damaged, either loads as a :class:`Session` whose every number is finite and in range, or
raises :class:`~puppetcam.FileFormatError` naming the file and the field (``cameras[1].timestamps_s[7]``).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path, PurePosixPath, PureWindowsPath

import numpy as np

from ..fields import REQUIRED, FieldReader, describe
from ..fileio import read_json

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
_TEXT = re.compile(r"[^\x00]*")  # free text: anything but NUL


def read_manifest(path):
    """The manifest's JSON object, its format and version checked. FileFormatError names the file (and the line
    of broken JSON) for anything that is not a manifest: too large, not UTF-8, not JSON, nested too deeply."""
    path = Path(path)
    doc = read_json(path, what="session manifest", max_bytes=MAX_MANIFEST_BYTES)
    FieldReader(path).header(doc, SESSION_FORMAT, SESSION_VERSION, what="session manifest")
    return doc


def parse_manifest(path, doc):
    """A :class:`Session` from the manifest ``doc`` (read from ``path`` by :func:`read_manifest`)."""
    path = Path(path)
    folder = path.parent
    r = FieldReader(path)
    fps = r.number(doc, "fps", positive=True, hi=MAX_FPS)
    sets = r.integer(doc, "sets", lo=0, hi=MAX_MANIFEST_BYTES)
    complete = r.boolean(doc, "complete", default=False)
    recovered = r.boolean(doc, "recovered", default=False)
    codec = _text(r, doc, "codec", "", default="")
    created = _text(r, doc, "created_utc", "", default="")
    raw_cams = r.list(doc, "cameras", min_len=1, max_len=MAX_CAMERAS)
    cameras = [_camera(r, folder, cam, f"cameras[{i}]", sets) for i, cam in enumerate(raw_cams)]
    ids = [c.camera_id for c in cameras]
    if len(set(ids)) != len(ids):
        raise r.fail("cameras", f"camera ids repeat: {ids}")
    return Session(folder=folder, fps=fps, codec=codec, complete=complete, created_utc=created,
                   cameras=tuple(cameras), recovered=recovered)


def _camera(r, folder, cam, where, sets):
    r.object(cam, None, where)
    cid = _text(r, cam, "id", where, nonempty=True, max_len=64)
    if not cid.isprintable():
        raise r.fail(r.name(where, "id"), f"must be a short printable name, got {describe(cid)}")
    video = _filename(r, cam, "video", where)
    calib = _filename(r, cam, "calibration", where, default=None)
    _filename(r, cam, "timestamps_file", where, default=None)
    state = r.string(cam, "state", where, default="ok", choices=CAMERA_STATES)
    for key in ("frames", "dropped", "reconnects"):
        r.integer(cam, key, where, lo=0, hi=MAX_MANIFEST_BYTES, default=0)
    r.number(cam, "source_fps", where, lo=0.0, hi=1e6, default=None)
    _text(r, cam, "source_fourcc", where, default="")
    return SessionCamera(
        camera_id=cid, video=folder / video,
        width=r.integer(cam, "width", where, lo=1, hi=MAX_SIZE_PX),
        height=r.integer(cam, "height", where, lo=1, hi=MAX_SIZE_PX),
        fps=r.number(cam, "fps", where, positive=True, hi=MAX_FPS),
        source=_text(r, cam, "source", where, default=""),
        calibration=None if calib is None else folder / calib,
        timestamps_s=_timestamps(r, cam, where, sets),
        state=state, reason=_text(r, cam, "reason", where, default=""),
    )


def _text(r, doc, key, where, *, default=REQUIRED, nonempty=False, max_len=MAX_TEXT):
    return r.string(doc, key, where, default=default, nonempty=nonempty, max_len=max_len, pattern=_TEXT,
                    hint="text without NUL characters")


def _filename(r, doc, key, where, *, default=REQUIRED):
    """A file inside the session folder, as a relative path (no drive, no root, no ``..``)."""
    value = r.string(doc, key, where, default=default, nonempty=True, max_len=MAX_TEXT, pattern=_TEXT,
                     hint="a file name")
    if value is None:
        return None
    for pure in (PurePosixPath(value), PureWindowsPath(value)):
        if pure.is_absolute() or pure.anchor or ".." in pure.parts or value.strip() in (".", ""):
            raise r.fail(r.name(where, key), f"must name a file inside the session folder, got {describe(value)}")
    return value


def _timestamps(r, cam, where, sets):
    """timestamps_s: ``sets`` times (null where the camera had no frame), never going back: shape (sets,)."""
    out = r.array(cam, "timestamps_s", where, shape=(sets,), nullable=True, lo=-MAX_TIME_S, hi=MAX_TIME_S)
    present = np.flatnonzero(np.isfinite(out))
    back = np.flatnonzero(np.diff(out[present]) < 0)
    if back.size:
        k, previous = present[back[0] + 1], present[back[0]]
        raise r.fail(f"{r.name(where, 'timestamps_s')}[{k}]",
                     f"goes back in time ({out[k]:g} s after {out[previous]:g} s)")
    return out
