"""Frames generated in memory: a list of images or a function of the frame index. For tests, benchmarks and
previews; the same interface as a camera or a file."""

from __future__ import annotations

import math
import time

import numpy as np

from .frames import Frame, SourceProperties
from .source import CaptureError, FrameSource


class MemorySource(FrameSource):
    """Frames from ``images`` (a sequence of (H, W, 3) uint8 arrays) or from ``render(index) -> image``.

    n_frames : number of frames for ``render`` (None: endless).
    fps : nominal rate; timestamps are ``index / fps``, or the monotonic clock when ``live`` is true.
    live : behave like a camera: not seekable, host timestamps. pace : (live only) frames come at ``fps`` on
        the source's own clock; a read waits for the next one, and frames nobody read in time are skipped,
        as a real camera drops them.
    """

    def __init__(self, images=None, *, render=None, n_frames=None, camera_id="cam0", fps=30.0, live=False,
                 pace=False, name=None):
        super().__init__(camera_id=camera_id)
        if (images is None) == (render is None):
            raise ValueError("give exactly one of images or render")
        if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be a positive number, got {fps!r}")
        if images is not None:
            images = [np.ascontiguousarray(im) for im in images]
            if not images:
                raise ValueError("images must not be empty")
            n_frames = len(images)
        elif n_frames is not None and int(n_frames) <= 0:
            raise ValueError(f"n_frames must be positive or None, got {n_frames!r}")
        self._images = images
        self._render = render
        self.n_frames = None if n_frames is None else int(n_frames)
        self.fps = float(fps)
        self.live = bool(live)
        self.pace = bool(pace)
        self._name = name or f"memory:{camera_id}"
        self._next = 0
        self._t0 = 0.0

    @property
    def name(self):
        return self._name

    def _image(self, index):
        image = self._images[index] if self._images is not None else self._render(index)
        if not (isinstance(image, np.ndarray) and image.dtype == np.uint8 and image.ndim == 3):
            raise CaptureError(self.name, f"frame {index} is not a uint8 (H, W, 3) image")
        return image

    def _open(self):
        first = self._image(0)
        self._next = 0
        self._t0 = time.monotonic()
        return SourceProperties(kind="device" if self.live else "synthetic", name=self.name,
                                width=first.shape[1], height=first.shape[0], fps=self.fps,
                                frame_count=None if self.live else self.n_frames, seekable=not self.live)

    def _read(self):
        index = self._next
        if self.live:
            if self.pace:  # a camera runs on its own clock: frames that nobody read in time are gone
                now = time.monotonic()
                index = max(index, math.ceil((now - self._t0) * self.fps - 1e-9))
                delay = self._t0 + index / self.fps - now
                if delay > 0:
                    time.sleep(delay)
            stamp = time.monotonic()
        else:
            stamp = index / self.fps
        if self.n_frames is not None and index >= self.n_frames:
            return None
        image = self._image(index)
        self._next = index + 1
        return Frame(image, index, stamp, self.camera_id)

    def _seek(self, index):
        self._next = index

    def _close(self):
        self._next = 0
