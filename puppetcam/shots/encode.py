"""A live camera's frame kept with its shot: encoded as PNG, or JPEG when a PNG would pass the size bound."""

from __future__ import annotations

import cv2
import numpy as np

from .shotset import MAX_IMAGE_BYTES, FrameSource

JPEG_QUALITIES = (95, 90, 80, 70, 50)  # tried in turn until the frame fits MAX_IMAGE_BYTES


def encode_frame(image) -> bytes:
    """The bytes of ``image`` (H, W, 3) uint8 BGR as PNG (lossless, so detecting it again gives the same markers),
    or as the best JPEG under :data:`~puppetcam.shots.MAX_IMAGE_BYTES` when the PNG is larger. ValueError when the
    image is not an image or does not fit even as a JPEG of quality 50."""
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8 or image.size == 0:
        raise ValueError(f"image must be an (H, W, 3) uint8 BGR frame, got {image.shape} {image.dtype}")
    ok, data = cv2.imencode(".png", image)
    if ok and data.nbytes <= MAX_IMAGE_BYTES:
        return data.tobytes()
    for q in JPEG_QUALITIES:
        ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, q])
        if ok and data.nbytes <= MAX_IMAGE_BYTES:
            return data.tobytes()
    raise ValueError(f"a {image.shape[1]}x{image.shape[0]} frame does not fit in {MAX_IMAGE_BYTES} bytes even as a "
                     f"JPEG of quality {JPEG_QUALITIES[-1]}")


def live_source(image) -> FrameSource:
    """The FrameSource of a live camera's frame: the frame itself, encoded (:func:`encode_frame`)."""
    return FrameSource(image=encode_frame(image))
