"""Recorded sessions: a folder with one video per camera and a manifest, replayed as one multi-camera source.

Layout of a session folder::

    session.json          the manifest ("format": "puppetcam.session", "version": 1)
    cam0.avi, cam1.avi    one video per camera (MJPG or FFV1 in AVI)
    cam0.calib.yaml       a copy of the camera's calibration, when one was given

The manifest lists, per camera, its video, frame size, rate, calibration file and one timestamp per *set*
(lockstep read) in seconds from the start of the session, ``null`` where the camera had no frame in that set;
the k-th non-null timestamp belongs to frame k of the camera's video. ``complete`` is false while recording
(the manifest is rewritten atomically every couple of seconds) and true once the recorder closed cleanly.
A session whose recorder was killed still opens: replay stops at the last frame that both the manifest and
the video hold.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import FileFormatError
from ..fileio import require_field
from .frames import Frame
from .multi import MultiCapture
from .source import CaptureError, FrameSource
from .video import VideoFileSource

logger = logging.getLogger(__name__)

SESSION_FORMAT = "puppetcam.session"
SESSION_VERSION = 1
MANIFEST_NAME = "session.json"
CODECS = {"mjpg": "MJPG", "ffv1": "FFV1"}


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

    def frame_of_set(self):
        """ndarray, shape (S,), int: the video frame index for each set, -1 where the camera had none."""
        present = np.isfinite(self.timestamps_s)
        out = np.full(self.timestamps_s.shape, -1, dtype=np.int64)
        out[present] = np.arange(int(present.sum()))
        return out


@dataclass(frozen=True)
class Session:
    folder: Path
    fps: float
    codec: str
    complete: bool
    created_utc: str
    cameras: tuple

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


def manifest_document(*, fps, codec, complete, created_utc, cameras, sets):
    """The manifest as a JSON-ready dict. ``cameras``: dicts with id, source, video, width, height, fps,
    calibration, timestamps_s (list with None), state, reason, dropped, reconnects."""
    return {
        "format": SESSION_FORMAT,
        "version": SESSION_VERSION,
        "complete": bool(complete),
        "created_utc": created_utc,
        "codec": codec,
        "fps": float(fps),
        "sets": int(sets),
        "cameras": cameras,
    }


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


def load_session(folder):
    """Parse and check ``folder/session.json``; returns a :class:`Session`. Raises FileFormatError naming the
    manifest and the field, CaptureError if the folder or a video is missing."""
    folder = Path(folder)
    path = folder / MANIFEST_NAME
    if not folder.is_dir():
        raise CaptureError(folder, "no such session folder")
    if not path.is_file():
        raise CaptureError(folder, f"is not a session folder (no {MANIFEST_NAME})")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise FileFormatError(path, f"line {exc.lineno}", f"not valid JSON: {exc.msg}") from None
    if not isinstance(doc, dict):
        raise FileFormatError(path, "", "expected a JSON object")
    if doc.get("format") != SESSION_FORMAT:
        raise FileFormatError(path, "format", f"expected {SESSION_FORMAT!r}, got {doc.get('format')!r}")
    if doc.get("version") != SESSION_VERSION:
        raise FileFormatError(path, "version", f"unsupported version {doc.get('version')!r} "
                                               f"(this puppetcam reads version {SESSION_VERSION})")
    fps = float(require_field(path, doc, "fps", (int, float)))
    sets = require_field(path, doc, "sets", int)
    raw_cams = require_field(path, doc, "cameras", list)
    if not raw_cams:
        raise FileFormatError(path, "cameras", "no cameras")
    cameras = []
    for i, cam in enumerate(raw_cams):
        where = f"cameras[{i}]."
        if not isinstance(cam, dict):
            raise FileFormatError(path, f"cameras[{i}]", "expected an object")
        cid = require_field(path, cam, "id", str, where)
        video = folder / require_field(path, cam, "video", str, where)
        stamps = require_field(path, cam, "timestamps_s", list, where)
        if len(stamps) != sets:
            raise FileFormatError(path, f"{where}timestamps_s", f"has {len(stamps)} entries, 'sets' is {sets}")
        if not all(t is None or isinstance(t, (int, float)) and not isinstance(t, bool) for t in stamps):
            raise FileFormatError(path, f"{where}timestamps_s", "entries must be numbers or null")
        calib = cam.get("calibration")
        if calib is not None and not isinstance(calib, str):
            raise FileFormatError(path, f"{where}calibration", f"expected a file name or null, got {calib!r:.60}")
        cameras.append(SessionCamera(
            camera_id=cid, video=video,
            width=require_field(path, cam, "width", int, where), height=require_field(path, cam, "height", int, where),
            fps=float(require_field(path, cam, "fps", (int, float), where)), source=str(cam.get("source", "")),
            calibration=None if calib is None else folder / calib,
            timestamps_s=np.array([math.nan if t is None else float(t) for t in stamps], dtype=float),
            state=str(cam.get("state", "ok")), reason=str(cam.get("reason", "")),
        ))
    ids = [c.camera_id for c in cameras]
    if len(set(ids)) != len(ids):
        raise FileFormatError(path, "cameras", f"camera ids repeat: {ids}")
    return Session(folder=folder, fps=fps, codec=str(doc.get("codec", "")), complete=bool(doc.get("complete")),
                   created_utc=str(doc.get("created_utc", "")), cameras=tuple(cameras))


class RecordedCameraSource(FrameSource):
    """A session camera's video with the recorded timestamps (frame k gets the k-th recorded timestamp)."""

    def __init__(self, camera):
        super().__init__(camera_id=camera.camera_id)
        self.camera = camera
        self._stamps = camera.timestamps_s[np.isfinite(camera.timestamps_s)]
        self._video = VideoFileSource(camera.video, camera_id=camera.camera_id)

    @property
    def name(self):
        return str(self.camera.video)

    def _open(self):
        self._video.open()
        props = self._video.properties
        if props.size != (self.camera.width, self.camera.height):
            self._video.close()
            raise CaptureError(self.name, f"is {props.width}x{props.height}, the session manifest says "
                                          f"{self.camera.width}x{self.camera.height}")
        return props

    def _read(self):
        frame = self._video.read()
        if frame is None or frame.index >= len(self._stamps):
            return None  # the video may hold a few frames more than the last manifest flush listed
        return Frame(frame.image, frame.index, float(self._stamps[frame.index]), self.camera_id)

    def _seek(self, index):
        self._video.seek(index)

    def _close(self):
        self._video.close()


def open_session(folder, *, threaded=False, timeout_s=2.0):
    """Replay a recorded session: a :class:`MultiCapture` (not yet open) giving the recorded sets, with the
    recorded timestamps, None where a camera had no frame. Use ``load_session`` for the calibration files."""
    session = load_session(folder)
    if not session.complete:
        logger.warning("%s: the recording did not finish cleanly; replaying what was saved", session.folder)
    sources, maps = [], {}
    for cam in session.cameras:
        sources.append(RecordedCameraSource(cam))
        table = cam.frame_of_set()
        maps[cam.camera_id] = (lambda n, table=table: int(table[n]) if 0 <= n < len(table) and table[n] >= 0
                               else None)
    return MultiCapture(sources, index_maps=maps, fps=session.fps, threaded=threaded, timeout_s=timeout_s,
                        max_sets=session.sets)
