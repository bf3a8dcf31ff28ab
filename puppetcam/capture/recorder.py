"""Writing a session folder (see :mod:`puppetcam.capture.session` for the layout) while capturing.

Each camera's video is encoded on its own writer thread behind a bounded queue, so encoding (FFV1 costs
about 20 ms per 640x480 frame) overlaps capture; when the encoder falls behind, :meth:`SessionWriter.write`
waits rather than dropping frames. The manifest is rewritten atomically every ``flush_interval_s`` and on
close, so a session interrupted at any moment is still a valid session.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import logging
import math
import queue
import shutil
import signal
import threading
import time
from pathlib import Path

import cv2

from ..fileio import atomic_write_text
from .frames import SourceProperties
from .session import CODECS, MANIFEST_NAME, dumps_manifest, manifest_document
from .source import CaptureError

logger = logging.getLogger(__name__)


class _Track:
    """One camera's video file and its encoder thread."""

    def __init__(self, path, fourcc, fps, size, depth):
        self.path = path
        self.writer = cv2.VideoWriter(str(path), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*fourcc), fps, size)
        if not self.writer.isOpened():
            raise CaptureError(path, f"cannot create a {fourcc} video (codec not available in this OpenCV?)")
        self.size = size
        self.error = None
        self._queue = queue.Queue(maxsize=depth)
        self._thread = threading.Thread(target=self._run, name=f"encode-{path.stem}", daemon=True)
        self._thread.start()

    def _run(self):
        while True:
            image = self._queue.get()
            if image is None:
                break
            if self.error is None:
                try:
                    self.writer.write(image)
                except cv2.error as exc:
                    self.error = f"encoding failed: {exc}"
        self.writer.release()

    def put(self, image):
        if self.error is not None:
            raise CaptureError(self.path, self.error)
        self._queue.put(image)

    def close(self):
        self._queue.put(None)
        self._thread.join()
        if self.error is not None:
            raise CaptureError(self.path, self.error)


class SessionWriter:
    """Record FrameSets into ``folder``.

    cameras : dict camera id -> SourceProperties (e.g. ``MultiCapture.properties()``), in camera order.
    fps : the rate written into the videos and the manifest.
    codec : ``"mjpg"`` (small, lossy, cheap) or ``"ffv1"`` (lossless, about 10x larger and slower).
    calibrations : dict camera id -> calibration YAML; each is copied into the session.
    flush_interval_s : how often the manifest is rewritten while recording.
    overwrite : allow a folder that already holds a session (its files are replaced).
    """

    def __init__(self, folder, cameras, *, fps, codec="mjpg", calibrations=None, flush_interval_s=2.0,
                 overwrite=False, queue_frames=64):
        if not isinstance(cameras, dict) or not cameras:
            raise ValueError("cameras must be a non-empty dict of camera id -> SourceProperties")
        for cid, props in cameras.items():
            if not isinstance(props, SourceProperties):
                raise ValueError(f"cameras[{cid!r}] must be SourceProperties (was the camera opened?), got {props!r}")
        if codec not in CODECS:
            raise ValueError(f"codec must be one of {sorted(CODECS)}, got {codec!r}")
        if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be a positive number, got {fps!r}")
        if not flush_interval_s > 0:
            raise ValueError(f"flush_interval_s must be positive, got {flush_interval_s!r}")
        calibrations = dict(calibrations or {})
        unknown = set(calibrations) - set(cameras)
        if unknown:
            raise ValueError(f"calibrations name unknown cameras {sorted(unknown)}; cameras are {list(cameras)}")
        for cid, calib in calibrations.items():
            if not Path(calib).is_file():
                raise ValueError(f"calibration for {cid}: no such file {calib}")
        self.folder = Path(folder)
        self.cameras = dict(cameras)
        self.fps = float(fps)
        self.codec = codec
        self.calibrations = {cid: Path(p) for cid, p in calibrations.items()}
        self.flush_interval_s = float(flush_interval_s)
        self.overwrite = bool(overwrite)
        self.queue_frames = int(queue_frames)
        self._tracks = {}
        self._stamps = {cid: [] for cid in cameras}
        self._status = {}
        self._t0 = None
        self._last_flush = 0.0
        self._created = ""
        self._open = False

    @property
    def sets(self):
        return len(next(iter(self._stamps.values())))

    @property
    def manifest_path(self):
        return self.folder / MANIFEST_NAME

    def open(self):
        folder = self.folder
        if folder.exists() and not folder.is_dir():
            raise CaptureError(folder, "exists and is not a folder")
        if folder.is_dir() and any(folder.iterdir()):
            if not (folder / MANIFEST_NAME).exists():
                raise CaptureError(folder, "exists, is not empty and is not a session; choose a new folder")
            if not self.overwrite:
                raise CaptureError(folder, "already holds a session (use a new folder, or --overwrite)")
        folder.mkdir(parents=True, exist_ok=True)
        self._created = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
        try:
            for cid, props in self.cameras.items():
                self._tracks[cid] = _Track(folder / f"{cid}.avi", CODECS[self.codec], self.fps, props.size,
                                           self.queue_frames)
            for cid, calib in self.calibrations.items():
                target = folder / f"{cid}.calib.yaml"
                if calib.resolve() != target.resolve():
                    shutil.copyfile(calib, target)
        except BaseException:
            self._abort_tracks()
            raise
        self._open = True
        self.flush()
        logger.info("recording %d cameras into %s (%s)", len(self.cameras), folder, self.codec)
        return self

    def write(self, frameset):
        """Append one FrameSet: each camera's frame goes to its video, its timestamp (or null) to the manifest."""
        if not self._open:
            raise CaptureError(self.folder, "write() on a SessionWriter that is not open")
        by_id = dict(zip(frameset.camera_ids, frameset.frames))
        unknown = set(by_id) - set(self.cameras)
        if unknown:
            raise ValueError(f"frameset has cameras {sorted(unknown)} this session does not record")
        if self._t0 is None:
            stamps = [f.timestamp_s for f in by_id.values() if f is not None]
            if not stamps:
                return  # nothing to record yet: the session starts at the first frame
            self._t0 = min(stamps)
        for cid in self.cameras:
            frame = by_id.get(cid)
            if frame is None:
                self._stamps[cid].append(None)
                continue
            track = self._tracks[cid]
            if (frame.width, frame.height) != track.size:
                raise ValueError(f"{cid}: frame is {frame.width}x{frame.height}, the session records "
                                 f"{track.size[0]}x{track.size[1]}")
            track.put(frame.image)
            self._stamps[cid].append(frame.timestamp_s - self._t0)
        for status in frameset.status:
            self._status[status.camera_id] = status
        now = time.monotonic()
        if now - self._last_flush >= self.flush_interval_s:
            self.flush()

    def flush(self, *, complete=False):
        """Rewrite the manifest atomically with everything recorded so far."""
        cams = []
        for cid, props in self.cameras.items():
            status = self._status.get(cid)
            cams.append({
                "id": cid, "source": props.name, "video": f"{cid}.avi", "width": props.width,
                "height": props.height, "fps": self.fps,
                "source_fps": props.fps if math.isfinite(props.fps) else None, "source_fourcc": props.fourcc,
                "calibration": f"{cid}.calib.yaml" if cid in self.calibrations else None,
                "frames": sum(t is not None for t in self._stamps[cid]),
                "state": status.state if status else "ok", "reason": status.reason if status else "",
                "dropped": status.dropped if status else 0, "reconnects": status.reconnects if status else 0,
                "timestamps_s": self._stamps[cid],
            })
        doc = manifest_document(fps=self.fps, codec=self.codec, complete=complete, created_utc=self._created,
                                cameras=cams, sets=self.sets)
        atomic_write_text(self.manifest_path, dumps_manifest(doc))
        self._last_flush = time.monotonic()

    def _abort_tracks(self):
        for track in self._tracks.values():
            try:
                track.close()
            except CaptureError as exc:
                logger.warning("%s", exc)

    def close(self):
        """Finish the videos and write the final manifest (``complete``: true)."""
        if not self._open:
            return
        self._open = False
        errors = []
        for track in self._tracks.values():
            try:
                track.close()
            except CaptureError as exc:
                errors.append(exc)
        self.flush(complete=not errors)
        logger.info("session %s: %d sets", self.folder, self.sets)
        if errors:
            raise errors[0]

    def __enter__(self):
        return self.open()

    def __exit__(self, exc_type, exc, tb):
        self.close()
        return False


def record(multi, writer, *, seconds=None, max_sets=None, stop=None, on_set=None):
    """Copy FrameSets from the open ``multi`` capture into the open ``writer``.

    Stops after ``seconds`` of wall time or ``max_sets`` sets, when the capture ends, or when ``stop`` (a
    threading.Event, e.g. from :func:`stop_on_interrupt`) is set. ``on_set(frameset)`` is called after each
    set is written (for progress display). Returns the number of sets read.
    """
    if seconds is not None and not seconds > 0:
        raise ValueError(f"seconds must be positive, got {seconds!r}")
    if max_sets is not None and int(max_sets) < 1:
        raise ValueError(f"max_sets must be >= 1, got {max_sets!r}")
    start = time.monotonic()
    n = 0
    while not (stop is not None and stop.is_set()):
        if seconds is not None and time.monotonic() - start >= seconds:
            break
        if max_sets is not None and n >= max_sets:
            break
        frameset = multi.read()
        if frameset is None:
            break
        writer.write(frameset)
        n += 1
        if on_set is not None:
            on_set(frameset)
    return n


@contextlib.contextmanager
def stop_on_interrupt():
    """While active, Ctrl-C (SIGINT) and SIGTERM set the yielded threading.Event instead of raising, so a
    recording loop can finish its current set and close the session cleanly. A second Ctrl-C raises
    KeyboardInterrupt as usual. Only works on the main thread; elsewhere the event is just never set."""
    stop = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(signum, frame):
        if stop.is_set() and signum == signal.SIGINT:
            raise KeyboardInterrupt
        stop.set()
        logger.info("stopping (signal %d); finishing the session", signum)

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
