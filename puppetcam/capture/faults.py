"""A source wrapper that misbehaves on purpose, to test that capture survives faults.

Faults, each starting after a number of good frames:

- ``"fail"``: reads raise :class:`CaptureError` (an unplugged camera, a truncated file) until the source is
  closed and opened again; the first ``reopen_failures`` reopen attempts fail too (the camera is still away).
- ``"empty"``: reads return frames with an empty image until the source is reopened (a driver handing out
  empty buffers).
- ``"raise"``: reads raise an unexpected exception (``RuntimeError`` unless ``exception`` is given), as a
  driver or library bug would, until the source is reopened.
- ``"stall"``: one read blocks for ``stall_s`` seconds (or until :meth:`FaultySource.release`), then returns
  its frame late.

``times`` is how often the fault strikes over the wrapper's life (None: every time the frame count comes
round again after a reopen, i.e. a fault that never heals).
"""

from __future__ import annotations

import threading

import numpy as np

from .frames import Frame
from .source import CaptureError, FrameSource

FAULTS = ("fail", "empty", "raise", "stall")


class FaultySource(FrameSource):
    """Wrap ``inner`` (a closed FrameSource) and inject ``fault`` after ``after`` good frames.

    The good-frame count runs over the wrapper's life, across reopens; after a reopen the fault strikes again
    once ``after`` more good frames have been delivered, until it has struck ``times`` times.
    """

    def __init__(self, inner, fault, *, after, times=1, reopen_failures=0, stall_s=5.0, exception=None):
        if not isinstance(inner, FrameSource):
            raise ValueError(f"inner must be a FrameSource, got {type(inner).__name__}")
        if fault not in FAULTS:
            raise ValueError(f"fault must be one of {FAULTS}, got {fault!r}")
        if int(after) < 0:
            raise ValueError(f"after must be >= 0, got {after!r}")
        if times is not None and int(times) < 1:
            raise ValueError(f"times must be >= 1 or None, got {times!r}")
        if int(reopen_failures) < 0:
            raise ValueError(f"reopen_failures must be >= 0, got {reopen_failures!r}")
        if not stall_s > 0:
            raise ValueError(f"stall_s must be positive, got {stall_s!r}")
        super().__init__(camera_id=inner.camera_id)
        self.inner = inner
        self.fault = fault
        self.after = int(after)
        self.times = None if times is None else int(times)
        self.reopen_failures = int(reopen_failures)
        self.stall_s = float(stall_s)
        self.exception = exception or RuntimeError("injected fault: the driver crashed")
        self.struck = 0  # how often the fault has struck
        self.good_frames = 0  # good frames delivered since the last strike (or creation)
        self.reads = 0
        self.opens = 0
        self._broken = False
        self._release = threading.Event()

    @property
    def name(self):
        return self.inner.name

    @property
    def live(self):
        return self.inner.live

    def release(self):
        """End a stall now (tests call this so no thread is left blocked)."""
        self._release.set()

    def _open(self):
        self.opens += 1
        if self._broken and self.reopen_failures > 0:
            self.reopen_failures -= 1
            raise CaptureError(self.name, "injected fault: the device is still absent")
        self._broken = False
        self.inner.open()
        return self.inner.properties

    def _close(self):
        self.inner.close()

    def _seek(self, index):
        self.inner.seek(index)

    def _due(self):
        return self.good_frames >= self.after and (self.times is None or self.struck < self.times)

    def _read(self):
        self.reads += 1
        if self._broken:
            return self._misbehave()
        if self._due():
            self.struck += 1
            self.good_frames = 0
            if self.fault == "stall":
                self._release.wait(self.stall_s)
            else:
                self._broken = True
                return self._misbehave()
        frame = self.inner.read()
        if frame is not None:
            self.good_frames += 1
        return frame

    def _misbehave(self):
        if self.fault == "fail":
            raise CaptureError(self.name, "injected fault: the device stopped delivering frames")
        if self.fault == "raise":
            raise self.exception
        return Frame(np.zeros((0, 0, 3), np.uint8), 0, 0.0, self.camera_id)
