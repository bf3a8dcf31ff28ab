"""Frames from a USB camera through OpenCV (the V4L2 backend on Linux, the default backend elsewhere), and the
:class:`DeviceMode` a camera is asked for."""

from __future__ import annotations

import logging
import os
import re
import stat
import sys
import time
from dataclasses import dataclass

import cv2

from .frames import Frame, SourceProperties
from .source import CaptureError, FrameSource
from .video import fourcc_to_str

logger = logging.getLogger(__name__)

V4L2_EXPOSURE_MANUAL = 1  # V4L2_CID_EXPOSURE_AUTO menu value, passed through by OpenCV's V4L2 backend
_LIST_HINT = "list cameras with 'v4l2-ctl --list-devices'"


def _check_fourcc(fourcc):
    if fourcc is None:
        return None
    if not (isinstance(fourcc, str) and len(fourcc) == 4 and fourcc.isprintable()):
        raise ValueError(f"fourcc must be four characters such as 'MJPG' or 'YUYV', got {fourcc!r}")
    return fourcc


def _check_positive(name, value, kind=float):
    if value is None:
        return None
    if not isinstance(value, (int, float)) or isinstance(value, bool) or value <= 0:
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    return kind(value)


def _check_count(name, value):
    """A positive whole number (an int, or a float with no fraction), or None."""
    if value is None:
        return None
    integral = isinstance(value, int) or (isinstance(value, float) and value.is_integer())
    if isinstance(value, bool) or not integral or value <= 0:
        raise ValueError(f"{name} must be a positive whole number of pixels, got {value!r}")
    return int(value)


def parse_size(text):
    """``"1280x720"`` -> ``(1280, 720)``; raises ValueError naming what was received otherwise."""
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", str(text))
    if match is None or not all(int(g) > 0 for g in match.groups()):
        raise ValueError(f"size must be WIDTHxHEIGHT in pixels such as 1280x720, got {text!r}")
    return int(match.group(1)), int(match.group(2))


@dataclass(frozen=True)
class DeviceMode:
    """The mode a live camera is asked for: ``width`` x ``height`` pixels at ``fps`` frames per second in the
    pixel format ``fourcc`` ("MJPG" by default, see :class:`DeviceSource`). None in a field keeps the driver's
    choice; width and height go together. The driver may still pick another mode (DeviceSource logs it)."""

    width: int | None = None
    height: int | None = None
    fps: float | None = None
    fourcc: str | None = "MJPG"

    def __post_init__(self):
        object.__setattr__(self, "width", _check_count("width", self.width))
        object.__setattr__(self, "height", _check_count("height", self.height))
        if (self.width is None) != (self.height is None):
            raise ValueError(f"give both width and height or neither, got {self.width!r} x {self.height!r}")
        object.__setattr__(self, "fps", _check_positive("fps", self.fps))
        _check_fourcc(self.fourcc)

    @property
    def size(self):
        """(width, height) or None."""
        return None if self.width is None else (self.width, self.height)

    def options(self):
        """The keyword options of :class:`DeviceSource` (and ``source_from_spec``) for this mode."""
        return {"width": self.width, "height": self.height, "fps": self.fps, "fourcc": self.fourcc}

    def __str__(self):
        parts = [f"{self.width}x{self.height}" if self.size else "default size"]
        if self.fps is not None:
            parts.append(f"{self.fps:g} fps")
        parts.append(self.fourcc or "driver's format")
        return " ".join(parts)


class DeviceSource(FrameSource):
    """A live camera.

    device : camera index (``0`` is ``/dev/video0`` on Linux) or a device path such as ``"/dev/video2"``.
    width, height, fps : requested mode; the driver may pick another, the actual mode is in
        :attr:`properties` and a difference is logged as a warning. None keeps the driver's current mode.
    fourcc : requested pixel format, ``"MJPG"`` by default: compressed frames let two cameras share one USB
        bus at 640x480x30; ``"YUYV"`` is uncompressed. None keeps the driver's choice.
    exposure : fix the exposure to this value, in the driver's units (on UVC cameras 100 microseconds; see
        ``v4l2-ctl -d /dev/video0 --list-ctrls``); None leaves auto exposure on. Auto exposure shifts the
        marker colours as the puppet moves, so fixing it is recommended.
    white_balance_k : fix the white balance to this colour temperature in kelvin; None leaves it automatic.
    buffer_size : driver buffers; 1 (the default) makes every read wait for a fresh frame instead of
        returning one that queued up while the program was busy.

    Frames are timestamped with ``time.monotonic()`` right after the grab, before decoding, so frames of
    several cameras can be compared. A camera that stops delivering raises :class:`CaptureError`.
    """

    live = True

    def __init__(self, device, *, camera_id="cam0", width=None, height=None, fps=None, fourcc="MJPG",
                 exposure=None, white_balance_k=None, buffer_size=1):
        super().__init__(camera_id=camera_id)
        if isinstance(device, bool) or not isinstance(device, (int, str, os.PathLike)):
            raise ValueError(f"device must be a camera index or a device path, got {device!r}")
        if isinstance(device, int) and device < 0:
            raise ValueError(f"device index must be >= 0, got {device}")
        self.device = device if isinstance(device, int) else os.fspath(device)
        self.width = _check_positive("width", width, int)
        self.height = _check_positive("height", height, int)
        self.fps = _check_positive("fps", fps)
        self.fourcc = _check_fourcc(fourcc)
        self.exposure = _check_positive("exposure", exposure)
        self.white_balance_k = _check_positive("white_balance_k", white_balance_k)
        self.buffer_size = _check_positive("buffer_size", buffer_size, int)
        self._cap = None
        self._next = 0
        self._pending = None
        self.refused = ()  # settings the driver did not accept, filled by open()

    @property
    def name(self):
        if sys.platform.startswith("linux") and isinstance(self.device, int):
            return f"/dev/video{self.device}"
        return str(self.device)

    def _check_node(self):
        """On Linux, say precisely why a device node cannot be used before asking OpenCV."""
        path = self.name
        if not os.path.exists(path):
            raise CaptureError(path, f"no such device ({_LIST_HINT})")
        if not stat.S_ISCHR(os.stat(path).st_mode):
            raise CaptureError(path, "is not a device node")
        if not os.access(path, os.R_OK | os.W_OK):
            raise CaptureError(path, "permission denied (add your user to the 'video' group and log in again)")

    def _open(self):
        linux = sys.platform.startswith("linux")
        if linux:
            self._check_node()
        backend = cv2.CAP_V4L2 if linux else cv2.CAP_ANY
        cap = cv2.VideoCapture(self.device, backend)
        if not cap.isOpened():
            cap.release()
            raise CaptureError(self.name, "cannot be opened as a camera (in use by another program, or not a "
                                          f"video capture node: UVC cameras also create metadata nodes; {_LIST_HINT})")
        refused = self._apply_settings(cap)
        ok = cap.grab()
        t = time.monotonic()
        ok, image = cap.retrieve() if ok else (False, None)
        if not ok or image is None or image.size == 0:
            cap.release()
            raise CaptureError(self.name, "opened but delivers no frames (busy in another program, or the "
                                          "requested mode is not supported; try --fourcc YUYV or a smaller size)")
        self._cap = cap
        self.refused = tuple(refused)
        self._next = 0
        self._pending = Frame(image, 0, t, self.camera_id)
        height, width = image.shape[:2]
        fps = cap.get(cv2.CAP_PROP_FPS)
        actual_fourcc = fourcc_to_str(cap.get(cv2.CAP_PROP_FOURCC))
        for what, want, got in (("width", self.width, width), ("height", self.height, height),
                                ("fps", self.fps, fps), ("fourcc", self.fourcc, actual_fourcc)):
            if want is not None and got and (want != got if what != "fps" else abs(want - got) > 0.5):
                logger.warning("%s: requested %s %s, the camera gives %s", self.name, what, want, got)
        return SourceProperties(kind="device", name=self.name, width=width, height=height,
                                fps=fps if fps > 0 else float("nan"), frame_count=None,
                                fourcc=actual_fourcc, seekable=False)

    def _apply_settings(self, cap):
        """Request the mode and fixed exposure/white balance; return the names of refused settings."""
        requests = []
        if self.fourcc is not None:  # the pixel format first: it limits the sizes on offer
            requests.append(("fourcc", cv2.CAP_PROP_FOURCC, cv2.VideoWriter_fourcc(*self.fourcc)))
        if self.width is not None:
            requests.append(("width", cv2.CAP_PROP_FRAME_WIDTH, self.width))
        if self.height is not None:
            requests.append(("height", cv2.CAP_PROP_FRAME_HEIGHT, self.height))
        if self.fps is not None:
            requests.append(("fps", cv2.CAP_PROP_FPS, self.fps))
        if self.buffer_size is not None:
            requests.append(("buffer_size", cv2.CAP_PROP_BUFFERSIZE, self.buffer_size))
        if self.exposure is not None:
            requests.append(("manual exposure", cv2.CAP_PROP_AUTO_EXPOSURE, V4L2_EXPOSURE_MANUAL))
            requests.append(("exposure", cv2.CAP_PROP_EXPOSURE, self.exposure))
        if self.white_balance_k is not None:
            requests.append(("manual white balance", cv2.CAP_PROP_AUTO_WB, 0))
            requests.append(("white balance", cv2.CAP_PROP_WB_TEMPERATURE, self.white_balance_k))
        refused = []
        for what, prop, value in requests:
            if not cap.set(prop, value):
                refused.append(what)
                logger.warning("%s: the driver refused %s = %s", self.name, what, value)
        return refused

    def _read(self):
        if self._pending is not None:
            frame, self._pending = self._pending, None
            self._next = 1
            return frame
        ok = self._cap.grab()
        t = time.monotonic()
        if not ok:
            raise CaptureError(self.name, "stopped delivering frames (unplugged, or a driver error)")
        ok, image = self._cap.retrieve()
        if not ok or image is None or image.size == 0:
            raise CaptureError(self.name, "delivered an empty frame")
        index = self._next
        self._next += 1
        return Frame(image, index, t, self.camera_id)

    def _close(self):
        if self._cap is not None:
            self._cap.release()
        self._cap = None
        self._pending = None
        self._next = 0
