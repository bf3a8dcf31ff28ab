"""Test videos and image sequences whose frames carry their own frame number, readable after lossy coding."""

from __future__ import annotations

import cv2
import numpy as np

BITS = 10  # frame numbers up to 1023
SIZE = (160, 120)


def numbered_image(number, size=SIZE, *, shade=0):
    """A BGR frame whose frame number is written in BITS vertical bands (black 0 / white 1), robust to MJPG."""
    w, h = size
    image = np.full((h, w, 3), shade, np.uint8)
    band = w // BITS
    for bit in range(BITS):
        if (number >> bit) & 1:
            image[: h // 2, bit * band:(bit + 1) * band] = 255
    image[h // 2:, :, 1] = (number * 7) % 256  # some texture that changes every frame
    return image


def frame_number(image):
    """Decode the frame number written by numbered_image."""
    h, w = image.shape[:2]
    band = w // BITS
    value = 0
    for bit in range(BITS):
        if image[: h // 2, bit * band + 2:(bit + 1) * band - 2].mean() > 127:
            value |= 1 << bit
    return value


def write_video(path, n_frames, *, fourcc="MJPG", fps=30.0, size=SIZE, first=0):
    writer = cv2.VideoWriter(str(path), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*fourcc), fps, size)
    assert writer.isOpened(), f"cannot write {fourcc} to {path}"
    for i in range(n_frames):
        writer.write(numbered_image(first + i, size))
    writer.release()
    return path


def write_images(folder, n_frames, *, pattern="frame_{:04d}.png", size=SIZE, first=0):
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(n_frames):
        path = folder / pattern.format(first + i)
        cv2.imwrite(str(path), numbered_image(first + i, size))
        paths.append(path)
    return paths


# -- damaged videos -------------------------------------------------------------------------------------------------
def overwrite(data, offset, n, rng):
    """``data`` with ``n`` random bytes written at ``offset``."""
    out = bytearray(data)
    out[offset:offset + n] = rng.integers(0, 256, len(out[offset:offset + n]), dtype=np.uint8).tobytes()
    return bytes(out)


def truncate(data, fraction):
    return data[: int(len(data) * fraction)]


def zero_header(data, n=512):
    return bytes(n) + data[n:]


def damaged_variants(data, rng, *, per_kind=6):
    """(label, bytes) of damaged copies of a video file: random bytes over the header, over early, middle and late
    frames (200 bytes each), truncations at several points, and a zeroed header."""
    size = len(data)
    out = []
    regions = {"header": (0, 400), "early": (400, size // 4), "middle": (size // 4, 3 * size // 4),
               "late": (3 * size // 4, size - 200)}
    for name, (lo, hi) in regions.items():
        for _ in range(per_kind):
            offset = int(rng.integers(lo, hi))
            out.append((f"{name} bytes at {offset}", overwrite(data, offset, 200, rng)))
    for fraction in (0.02, 0.1, 0.3, 0.5, 0.77, 0.95, 0.999):
        out.append((f"truncated at {fraction:.0%}", truncate(data, fraction)))
    out.append(("zeroed header", zero_header(data)))
    return out
