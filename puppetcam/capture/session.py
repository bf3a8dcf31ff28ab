"""Recorded sessions: a folder with one video per camera and a manifest, replayed as one multi-camera source.

Layout of a session folder::

    session.json            the manifest ("format": "puppetcam.session", "version": 1)
    cam0.avi, cam1.avi      one video per camera (MJPG or FFV1 in AVI)
    cam0.calib.yaml         a copy of the camera's calibration, when one was given
    cam0.timestamps.tsv     while recording only: each frame's set and time as it reaches the video
    puppet.toml             optional: the puppet the session was recorded with (a measured one, as
                            ``puppetcam calibrate puppet`` writes), replayed with when no other is given

The manifest lists, per camera, its video, frame size, rate, calibration file and one timestamp per *set*
(lockstep read) in seconds from the start of the session, ``null`` where the camera had no frame in that set;
the k-th non-null timestamp belongs to frame k of the camera's video. It is written when recording starts (so
the folder is a session at once), rewritten atomically every couple of seconds and on close; ``complete`` is
false until the recorder closed cleanly. A session whose recorder was killed is rebuilt from its videos and
timestamp files when it is loaded (:func:`~puppetcam.capture.recovery.recover_session`): every frame that reached
a video is replayed, with its recorded time, and the session says ``recovered``.
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

import numpy as np

from .frames import Frame, SourceProperties
from .manifest import (CODECS, MANIFEST_NAME, SESSION_FORMAT, SESSION_VERSION, Session, SessionCamera,
                       dumps_manifest, manifest_document, parse_manifest, read_manifest)
from .multi import MultiCapture
from .recovery import needs_recovery, recover_session
from .source import CaptureError, FrameSource
from .video import VideoFileSource

logger = logging.getLogger(__name__)

SESSION_PUPPET_NAME = "puppet.toml"

__all__ = ["CODECS", "MANIFEST_NAME", "SESSION_FORMAT", "SESSION_VERSION", "RecordedCameraSource", "Session",
           "SessionCamera", "dumps_manifest", "load_session", "manifest_document", "open_session",
           "recover_session", "session_puppet"]


def session_puppet(folder):
    """The puppet file a session folder carries (``puppet.toml`` beside its manifest), or None."""
    path = Path(folder) / SESSION_PUPPET_NAME
    return path if path.is_file() and (Path(folder) / MANIFEST_NAME).is_file() else None


def load_session(folder):
    """Parse and check ``folder/session.json``; returns a :class:`Session`. Raises FileFormatError naming the
    manifest and the field, CaptureError if the folder or its manifest is missing.

    A session whose recorder was killed (``complete`` false, timestamp files left) is rebuilt by
    :func:`recover_session`, which saves the rebuilt manifest when it can (so this happens once) and logs a
    warning; the result says ``recovered``.
    """
    folder = Path(folder)
    path = folder / MANIFEST_NAME
    if not folder.is_dir():
        raise CaptureError(folder, "no such session folder")
    if not path.is_file():
        raise CaptureError(folder, f"is not a session folder (no {MANIFEST_NAME})")
    doc = read_manifest(path)
    session = parse_manifest(path, doc)
    if needs_recovery(session, folder, doc):
        return recover_session(folder)
    return session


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

    @property
    def skipped(self):
        return self._video.skipped

    @property
    def skipped_count(self):
        return self._video.skipped_count

    def _open(self):
        if len(self._stamps) == 0:  # nothing of this camera reached its video (a recorder killed at once)
            cam = self.camera
            return SourceProperties(kind="video", name=self.name, width=cam.width, height=cam.height, fps=cam.fps,
                                    frame_count=0, seekable=True)
        self._video.open()
        props = self._video.properties
        if props.size != self.camera.size:
            self._video.close()
            raise CaptureError(self.name, f"is {props.width}x{props.height}, the session manifest says "
                                          f"{self.camera.width}x{self.camera.height}")
        # the frames the session lists are the frames this camera has: a shorter video is missing the rest
        return dataclasses.replace(props, frame_count=len(self._stamps))

    def _read(self):
        if not self._video.is_open:
            return None
        frame = self._video.read()
        if frame is None:
            self.end_reason = self._video.end_reason
            return None
        if frame.index >= len(self._stamps):
            return None  # the video may hold a few frames more than the manifest lists
        return Frame(frame.image, frame.index, float(self._stamps[frame.index]), self.camera_id)

    def _seek(self, index):
        if self._video.is_open:
            self._video.seek(index)

    def _close(self):
        self._video.close()


class SessionReplay(MultiCapture):
    """The MultiCapture of a session replay: a camera whose video cannot be opened is left out (it falls out of
    every set it has frames in), unless no camera's video opens."""

    def open(self):
        super().open()
        status = self.status()
        if all(s.state != "ok" for s in status):
            self.close()
            detail = "; ".join(f"{s.camera_id}: {s.reason}" for s in status)
            names = ", ".join(ch.source.name for ch in self._channels)
            raise CaptureError(names, f"no video of the session can be read ({detail})")
        for s in status:
            if s.state != "ok":
                logger.warning("%s: replaying without it: %s", s.camera_id, s.reason)
        return self


def open_session(folder, *, threaded=False, timeout_s=2.0):
    """Replay a recorded session: a :class:`MultiCapture` (not yet open) giving the recorded sets, with the
    recorded timestamps, None where a camera had no frame. ``FrameSet.missing`` flags the sets where a camera
    should have had one: its video is damaged, shorter than the manifest says, or cannot be opened (the replay
    goes on with the other cameras; CaptureError when none opens). Use ``load_session`` for the calibration
    files."""
    session = load_session(folder)
    if not session.complete:
        logger.warning("%s: the recording did not finish cleanly; replaying what was saved", session.folder)
    sources, maps = [], {}
    for cam in session.cameras:
        sources.append(RecordedCameraSource(cam))
        table = cam.frame_of_set()
        maps[cam.camera_id] = (lambda n, table=table: int(table[n]) if 0 <= n < len(table) and table[n] >= 0
                               else None)
    return SessionReplay(sources, index_maps=maps, fps=session.fps, threaded=threaded, timeout_s=timeout_s,
                         max_sets=session.sets, allow_missing=True)
