"""One captured image and the facts about the source it came from.

A :class:`Frame` is a value: the BGR image (read-only), its index in the source, its timestamp and the camera
it came from. :class:`SourceProperties` describes a source once it is open.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SOURCE_KINDS = ("device", "video", "images", "synthetic")


@dataclass(frozen=True)
class Frame:
    """One image from one camera.

    image : ndarray, shape (H, W, 3), uint8, BGR channel order, read-only. Sources never deliver an empty image,
        but a misbehaving driver or wrapper can, so an image of shape (0, 0, 3) is representable and
        :attr:`empty` says so; :class:`~puppetcam.capture.multi.MultiCapture` treats it as a fault.
    index : frame number in its source (0-based; for a video file the frame number in the file, for a device
        the count of frames delivered since it was opened).
    timestamp_s : seconds. Files: the frame's presentation time in the file. Devices: the host's monotonic
        clock (``time.monotonic()``) just after the frame was grabbed, shared by all cameras of the process.
    camera_id : the name of the camera, e.g. ``"cam0"``.
    """

    image: np.ndarray
    index: int
    timestamp_s: float
    camera_id: str

    def __post_init__(self):
        image = self.image
        if not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
            got = (f"{image.dtype} array of shape {image.shape}" if isinstance(image, np.ndarray)
                   else type(image).__name__)
            raise ValueError(f"image must be a uint8 array of shape (H, W, 3), got {got}")
        if int(self.index) < 0:
            raise ValueError(f"index must be >= 0, got {self.index}")
        if not math.isfinite(float(self.timestamp_s)):
            raise ValueError(f"timestamp_s must be finite, got {self.timestamp_s}")
        if not isinstance(self.camera_id, str) or not self.camera_id:
            raise ValueError(f"camera_id must be a non-empty string, got {self.camera_id!r}")
        if image.flags.writeable:
            image = image.view()
            image.setflags(write=False)
            object.__setattr__(self, "image", image)
        object.__setattr__(self, "index", int(self.index))
        object.__setattr__(self, "timestamp_s", float(self.timestamp_s))

    @property
    def empty(self):
        return self.image.size == 0

    @property
    def width(self):
        return self.image.shape[1]

    @property
    def height(self):
        return self.image.shape[0]


@dataclass(frozen=True)
class SourceProperties:
    """What an open source delivers.

    kind : one of ``"device"``, ``"video"``, ``"images"``, ``"synthetic"``.
    name : the device or file the source reads, as the user gave it (used in error messages).
    width, height : frame size in pixels.
    fps : frames per second (nominal for devices and files; NaN when unknown).
    frame_count : number of frames for a finite source (a video's count comes from its container and can be
        an estimate), None for a live device.
    fourcc : the pixel format or codec as four characters, "" when unknown.
    seekable : whether :meth:`FrameSource.seek` works.
    """

    kind: str
    name: str
    width: int
    height: int
    fps: float
    frame_count: int | None
    fourcc: str = ""
    seekable: bool = False

    def __post_init__(self):
        if self.kind not in SOURCE_KINDS:
            raise ValueError(f"kind must be one of {SOURCE_KINDS}, got {self.kind!r}")
        if int(self.width) <= 0 or int(self.height) <= 0:
            raise ValueError(f"{self.name}: frame size must be positive, got {self.width}x{self.height}")
        object.__setattr__(self, "fps", float(self.fps))

    @property
    def live(self):
        return self.kind == "device"

    @property
    def size(self):
        """(width, height), the order OpenCV uses for sizes."""
        return (int(self.width), int(self.height))
