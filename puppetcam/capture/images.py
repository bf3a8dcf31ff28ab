"""Frames from a sequence of image files: a folder of images, or a printf pattern such as
``shots/frame_%04d.png``."""

from __future__ import annotations

import math
import re
from pathlib import Path

import cv2
import numpy as np

from .frames import Frame, SourceProperties
from .source import CaptureError, FrameSource

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".pgm", ".ppm")
DEFAULT_SEQUENCE_FPS = 30.0
_PRINTF = re.compile(r"%(0?)(\d*)d")


def _natural_key(path):
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", path.name)]


def is_sequence_pattern(spec):
    """True if ``spec`` holds exactly one printf integer field (``%d``, ``%04d``)."""
    return len(_PRINTF.findall(str(spec))) == 1


def list_sequence(spec):
    """The image files of a sequence, in frame order.

    spec : a folder (every image file in it, in natural order: frame_2 before frame_10) or a pattern with one
        ``%d``/``%04d`` field in the file name (files matching it, ordered by their number; gaps are allowed).
    Raises CaptureError when the folder or pattern matches no image.
    """
    spec = str(spec)
    if is_sequence_pattern(spec):
        pattern = Path(spec)
        folder = pattern.parent
        if _PRINTF.search(str(folder)):
            raise CaptureError(spec, "the %d field must be in the file name, not in the folder")
        if not folder.is_dir():
            raise CaptureError(spec, f"no such folder {folder}")
        match = _PRINTF.search(pattern.name)
        head, tail = pattern.name[: match.start()], pattern.name[match.end():]
        width = match.group(2)
        digits = rf"\d{{{int(width)}}}" if match.group(1) and width else r"\d+"
        regex = re.compile(re.escape(head) + f"({digits})" + re.escape(tail) + r"\Z")
        numbered = []
        for path in folder.iterdir():
            m = regex.match(path.name)
            if m and path.is_file():
                numbered.append((int(m.group(1)), path))
        numbered.sort()
        files = [path for _, path in numbered]
    else:
        folder = Path(spec)
        if not folder.exists():
            raise CaptureError(spec, "no such folder")
        if not folder.is_dir():
            raise CaptureError(spec, "is not a folder (an image sequence is a folder or a pattern like frame_%04d.png)")
        files = sorted((p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES),
                       key=_natural_key)
    if not files:
        problem = "no file matches the pattern" if is_sequence_pattern(spec) else "contains no image files"
        raise CaptureError(spec, problem)
    return files


class ImageSequenceSource(FrameSource):
    """Read a folder or pattern of images as frames 0, 1, 2, ... (seekable).

    spec : folder or ``frame_%04d.png`` pattern, see :func:`list_sequence`.
    fps : frame rate used for the timestamps (``index / fps``), 30 unless given.
    Frame ``k`` is the k-th file. The first readable image sets the sequence's size; a file that cannot be read
    as an image, or whose image has another size, is skipped (logged, listed in :attr:`skipped`), so its index
    is a gap. Grey images are converted to BGR.
    """

    def __init__(self, spec, *, camera_id="cam0", fps=DEFAULT_SEQUENCE_FPS):
        super().__init__(camera_id=camera_id)
        if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be a positive number, got {fps!r}")
        self.spec = str(spec)
        self.fps = float(fps)
        self._files = []
        self._next = 0
        self._size = None

    @property
    def name(self):
        return self.spec

    @property
    def files(self):
        """The image files in frame order (after open())."""
        return list(self._files)

    def _load(self, path):
        """The image in ``path`` as (H, W, 3) uint8, or None when it is not an image OpenCV can read."""
        try:
            image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        except cv2.error:
            return None
        if not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.ndim != 3 or image.size == 0:
            return None
        return image

    def _open(self):
        self._files = list_sequence(self.spec)
        self._next = 0
        self._size = None
        for path in self._files:  # the unreadable ones are reported when read
            image = self._load(path)
            if image is not None:
                self._size = (image.shape[1], image.shape[0])
                break
        if self._size is None:
            raise CaptureError(self.spec, f"none of its {len(self._files)} files is an image OpenCV can read")
        return SourceProperties(
            kind="images", name=self.spec, width=self._size[0], height=self._size[1], fps=self.fps,
            frame_count=len(self._files), fourcc="", seekable=True,
        )

    def _read(self):
        while self._next < len(self._files):
            index = self._next
            self._next = index + 1
            path = self._files[index]
            image = self._load(path)
            if image is None:
                self._skip_frame(index, f"{path.name} is not an image OpenCV can read")
                continue
            if (image.shape[1], image.shape[0]) != self._size:
                self._skip_frame(index, f"{path.name} is {image.shape[1]}x{image.shape[0]}, "
                                        f"the sequence is {self._size[0]}x{self._size[1]}")
                continue
            return Frame(image, index, index / self.fps, self.camera_id)
        return None

    def _seek(self, index):
        self._next = index

    def _close(self):
        self._files = []
        self._next = 0
