"""Writing a session folder (see :mod:`puppetcam.capture.session` for the layout) while capturing.

Each camera's video is encoded on its own writer thread behind a bounded queue, so encoding (FFV1 costs
about 20 ms per 640x480 frame) overlaps capture; when the encoder falls behind, :meth:`SessionWriter.write`
waits rather than dropping frames.

What survives what: the manifest is written when recording starts and rewritten atomically every
``flush_interval_s`` and on close, so a Ctrl-C or SIGTERM (through :func:`stop_on_interrupt`) leaves a complete
session. Against a SIGKILL or a crash, each encoder thread appends every frame's set and time to the camera's
timestamp file as it hands the frame to the video (see :mod:`puppetcam.capture.recovery`), and the recorder
holds a lock on the folder while it runs; loading a session whose recorder died rebuilds it from the videos
and those files, so what is lost is only what the video encoder had not yet written out (a fraction of a
second).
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
from .manifest import CODECS, MANIFEST_NAME, dumps_manifest, manifest_document
from .recovery import TIMESTAMPS_SUFFIX, RecordingLock, TimestampLog, timestamps_name
from .source import CaptureError

logger = logging.getLogger(__name__)


class _Track:
    """One camera's video file, its timestamp file and its encoder thread."""

    def __init__(self, path, fourcc, fps, size, depth, stamps_path):
        self.path = path
        self.writer = cv2.VideoWriter(str(path), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*fourcc), fps, size)
        if not self.writer.isOpened():
            raise CaptureError(path, f"cannot create a {fourcc} video (codec not available in this OpenCV?)")
        try:
            self.stamps = TimestampLog(stamps_path)
        except OSError as exc:
            self.writer.release()
            raise CaptureError(stamps_path, f"cannot be created: {exc.strerror or exc}") from None
        self.size = size
        self.error = None
        self._queue = queue.Queue(maxsize=depth)
        self._thread = threading.Thread(target=self._run, name=f"encode-{path.stem}", daemon=True)
        self._thread.start()

    def _run(self):
        while True:
            item = self._queue.get()
            if item is None:
                break
            image, set_index, stamp = item
            if self.error is None:
                try:
                    self.writer.write(image)
                    # after the frame went to the encoder: a line never names a frame the video was not given
                    self.stamps.append(set_index, stamp)
                except cv2.error as exc:
                    self.error = f"encoding failed: {exc}"
                except OSError as exc:
                    self.error = f"cannot write {self.stamps.path}: {exc.strerror or exc}"
        self.writer.release()
        self.stamps.close()

    def put(self, image, set_index, stamp):
        if self.error is not None:
            raise CaptureError(self.path, self.error)
        self._queue.put((image, set_index, stamp))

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
    queue_frames : frames each camera's encoder queue holds (default: half a second's worth, 4 to 64); what is in
        the queue when the recorder is killed is lost with it.
    """

    def __init__(self, folder, cameras, *, fps, codec="mjpg", calibrations=None, flush_interval_s=2.0,
                 overwrite=False, queue_frames=None):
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
        if queue_frames is None:
            queue_frames = min(64, max(4, round(self.fps / 2)))
        if isinstance(queue_frames, bool) or not isinstance(queue_frames, int) or queue_frames < 1:
            raise ValueError(f"queue_frames must be a whole number >= 1, got {queue_frames!r}")
        self.queue_frames = queue_frames
        self._tracks = {}
        self._stamps = {cid: [] for cid in cameras}
        self._status = {}
        self._t0 = None
        self._last_flush = 0.0
        self._created = ""
        self._open = False
        self._lock = None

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
        self._lock = RecordingLock(folder).acquire()
        self._created = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
        try:
            for stale in folder.glob(f"*{TIMESTAMPS_SUFFIX}"):  # left by an earlier, overwritten session
                stale.unlink()
            for cid, props in self.cameras.items():
                self._tracks[cid] = _Track(folder / f"{cid}.avi", CODECS[self.codec], self.fps, props.size,
                                           self.queue_frames, folder / timestamps_name(cid))
            for cid, calib in self.calibrations.items():
                target = folder / f"{cid}.calib.yaml"
                if calib.resolve() != target.resolve():
                    shutil.copyfile(calib, target)
            self._open = True
            self.flush()  # the folder is a session from the start
        except BaseException:
            self._open = False
            self._abort_tracks()
            self._lock.release()
            raise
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
        set_index = self.sets
        for cid in self.cameras:
            frame = by_id.get(cid)
            if frame is not None and (frame.width, frame.height) != self._tracks[cid].size:
                raise ValueError(f"{cid}: frame is {frame.width}x{frame.height}, the session records "
                                 f"{self._tracks[cid].size[0]}x{self._tracks[cid].size[1]}")
        for cid in self.cameras:
            frame = by_id.get(cid)
            if frame is None:
                self._stamps[cid].append(None)
                continue
            stamp = frame.timestamp_s - self._t0
            self._tracks[cid].put(frame.image, set_index, stamp)
            self._stamps[cid].append(stamp)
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
                "timestamps_file": timestamps_name(cid), "timestamps_s": self._stamps[cid],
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
        """Finish the videos and write the final manifest (``complete``: true); the timestamp files, now in the
        manifest, are removed."""
        if not self._open:
            return
        self._open = False
        errors = []
        for track in self._tracks.values():
            try:
                track.close()
            except CaptureError as exc:
                errors.append(exc)
        try:
            self.flush(complete=not errors)
            if not errors:
                for cid in self.cameras:
                    (self.folder / timestamps_name(cid)).unlink(missing_ok=True)
        finally:
            self._lock.release()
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
    """While active, Ctrl-C (SIGINT), SIGTERM and SIGHUP (the terminal closed; unless ignored, as under nohup) set
    the yielded threading.Event instead of ending the process, so a recording loop can finish its current set
    and close the session cleanly. A second Ctrl-C raises KeyboardInterrupt as usual (the session is still
    closed on the way out). Only works on the main thread; elsewhere the event is just never set."""
    stop = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(signum, frame):
        if stop.is_set() and signum == signal.SIGINT:
            raise KeyboardInterrupt
        stop.set()
        logger.info("stopping (signal %d); finishing the session", signum)

    signums = [signal.SIGINT, signal.SIGTERM]
    if hasattr(signal, "SIGHUP") and signal.getsignal(signal.SIGHUP) is not signal.SIG_IGN:  # nohup: keep going
        signums.append(signal.SIGHUP)
    previous = {sig: signal.signal(sig, handler) for sig in signums}
    try:
        yield stop
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
