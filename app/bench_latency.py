"""The app's own latency for ``puppetcam bench app``: from a frame's capture timestamp to its fit being painted.

A live camera stamps each frame with ``time.monotonic()`` as its grab returns (:class:`puppetcam.capture.
DeviceSource`), before decoding; what came before that moment (exposure, read-out, the USB transfer, the
driver) is the camera's own delay, which no program can see. :class:`PacedFileCamera` plays a video file the way
such a camera delivers: frame ``k`` is due at ``start + k / fps`` on the host's clock, a read waits for the next
due frame (a driver with one buffer, as DeviceSource asks for: a late reader gets the newest frame, never a
queued one), stamps it then, and decodes it after the stamp. It reports itself as a live source, so the capture
runs threaded and unpaced, exactly as with webcams. The window carries each picture's capture time
(``Packet.captured_s`` -> ``CameraView.captured_s``); the latency of a picture is the host's clock at the end of
the first paint of it in its camera view minus that time, so it holds the wait for the frame-set's other
camera, detection, the solve, the overlay, the hand-over to the GUI thread and the paint. Under the offscreen
platform (and Xvfb) the compositor and the monitor's refresh come on top of that on a real screen.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from puppetcam.capture import FrameSource, SourceProperties, VideoFileSource
from puppetcam.capture.frames import Frame

TARGET_MS = 50.0  # on top of the camera's own delay: pose to character under ~100 ms with a typical webcam


class PacedFileCamera(FrameSource):
    """A video file delivered like a live camera (see the module's description), looping at its end.

    clock : the time function (``time.monotonic``, the clock live cameras stamp with); sleep : how to wait.
    """

    live = True

    def __init__(self, path, *, camera_id="cam0", clock=time.monotonic, sleep=time.sleep):
        super().__init__(camera_id=camera_id)
        self.path = Path(path)
        self._clock, self._sleep = clock, sleep
        self._file = None
        self._start = None
        self._due = -1  # the last frame delivered, on the camera's own count
        self._position = -1  # the last frame decoded from the file, on the same count

    @property
    def name(self):
        return f"{self.path} (paced like a camera)"

    def _open(self):
        self._file = VideoFileSource(self.path, camera_id=self.camera_id).open()
        props = self._file.properties
        if not (math.isfinite(props.fps) and props.fps > 0):
            raise ValueError(f"{self.path}: the file gives no frame rate to play it at")
        self._start, self._due, self._position = None, -1, -1
        return SourceProperties(kind="device", name=self.name, width=props.width, height=props.height,
                                fps=props.fps, frame_count=None, fourcc=props.fourcc, seekable=False)

    def _read(self):
        fps = self._file.properties.fps
        now = self._clock()
        if self._start is None:
            self._start = now
        # the next frame the camera makes after the last one given (later ones when the reader came late)
        k = max(self._due + 1, math.ceil((now - self._start) * fps - 1e-9))
        wait = self._start + k / fps - now
        if wait > 0:
            self._sleep(wait)
        stamp = self._clock()
        self._due = k
        image = None
        while self._position < k:  # decode up to it (frames the reader missed are decoded and dropped)
            frame = self._file.read()
            if frame is None:  # the file ended: play it again
                self._file.close()
                self._file.open()
                frame = self._file.read()
            self._position += 1
            image = frame.image
        return Frame(image, k, stamp, self.camera_id)

    def _close(self):
        if self._file is not None:
            self._file.close()
            self._file = None


def paced_opener(walk):
    """The worker's opener for the sample session folder ``walk``: its two videos as paced cameras, with their
    calibrations."""
    from puppetcam.calibration.yaml_io import load_intrinsics
    from puppetcam.capture import MultiCapture

    def opener():
        ids = ("cam0", "cam1")
        sources = [PacedFileCamera(Path(walk) / f"{cid}.avi", camera_id=cid) for cid in ids]
        cams = [load_intrinsics(Path(walk) / f"{cid}.calib.yaml") for cid in ids]
        return MultiCapture(sources), cams, ids
    return opener


def summary(latencies_s, worker_s=()):
    """Median, p95 and max in ms of the latencies (s) and how many there are; of ``worker_s`` (capture to the
    worker's packet published: fit and pictures ready) the median and p95."""
    a = 1000.0 * np.asarray(latencies_s, dtype=float)
    w = 1000.0 * np.asarray(worker_s, dtype=float)

    def q(x, p):
        return float(np.quantile(x, p)) if x.size else math.nan
    return {"latency_median_ms": q(a, 0.5), "latency_p95_ms": q(a, 0.95), "latency_max_ms": q(a, 1.0),
            "latency_frames": int(a.size), "latency_to_fit_median_ms": q(w, 0.5), "latency_to_fit_p95_ms": q(w, 0.95)}


def published_latencies(worker_class, record, clock=time.monotonic):
    """Wrap ``worker_class._publish`` so each packet adds (clock() minus its ``captured_s``) to ``record``."""
    original = worker_class._publish

    def publish(self, packet):
        if math.isfinite(packet.captured_s):
            record.append(clock() - packet.captured_s)
        original(self, packet)
    worker_class._publish = publish
    return lambda: setattr(worker_class, "_publish", original)


def painted_latencies(view_class, record, clock=time.monotonic):
    """Wrap ``view_class.paintEvent`` so the first paint of each picture adds (clock() after the paint minus the
    picture's ``captured_s``) to ``record``; returns the undo."""
    original = view_class.paintEvent

    def paint(self, event):
        original(self, event)
        captured = getattr(self, "captured_s", math.nan)
        if math.isfinite(captured) and captured != getattr(self, "_latency_seen", None):
            self._latency_seen = captured
            record.append(clock() - captured)
    view_class.paintEvent = paint
    return lambda: setattr(view_class, "paintEvent", original)
