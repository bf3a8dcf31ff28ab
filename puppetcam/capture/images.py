"""Frames from a sequence of image files: a folder of images, or a printf pattern such as
``shots/frame_%04d.png``."""

from __future__ import annotations

import math
import re
from pathlib import Path

import cv2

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
    All images must have the size of the first; grey images are converted to BGR.
    """

    def __init__(self, spec, *, camera_id="cam0", fps=DEFAULT_SEQUENCE_FPS):
        super().__init__(camera_id=camera_id)
        if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be a positive number, got {fps!r}")
        self.spec = str(spec)
        self.fps = float(fps)
        self._files = []
        self._next = 0

    @property
    def name(self):
        return self.spec

    @property
    def files(self):
        """The image files in frame order (after open())."""
        return list(self._files)

    def _load(self, path):
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is None:
            raise CaptureError(path, "not an image OpenCV can read")
        return image

    def _open(self):
        self._files = list_sequence(self.spec)
        first = self._load(self._files[0])
        self._next = 0
        return SourceProperties(
            kind="images", name=self.spec, width=first.shape[1], height=first.shape[0], fps=self.fps,
            frame_count=len(self._files), fourcc="", seekable=True,
        )

    def _read(self):
        index = self._next
        if index >= len(self._files):
            return None
        path = self._files[index]
        image = self._load(path)
        props = self._properties
        if image.shape[1] != props.width or image.shape[0] != props.height:
            raise CaptureError(path, f"is {image.shape[1]}x{image.shape[0]}, "
                                     f"the sequence is {props.width}x{props.height}")
        self._next = index + 1
        return Frame(image, index, index / self.fps, self.camera_id)

    def _seek(self, index):
        self._next = index

    def _close(self):
        self._files = []
        self._next = 0
