"""Frames from a video file (anything OpenCV's FFmpeg backend reads: avi, mp4, mkv, webm, ...), with
frame-exact seeking."""

from __future__ import annotations

import logging
import os
from pathlib import Path

import cv2

from .frames import Frame, SourceProperties
from .source import CaptureError, FrameSource

logger = logging.getLogger(__name__)

_FORWARD_DECODE_LIMIT = 30  # seeking this few frames ahead decodes forward instead of asking the demuxer


def fourcc_to_str(code):
    """OpenCV's integer FOURCC -> four characters ("" for 0 or non-printable codes)."""
    code = int(code)
    chars = "".join(chr((code >> (8 * i)) & 0xFF) for i in range(4))
    return chars if code > 0 and chars.isprintable() else ""


class VideoFileSource(FrameSource):
    """Read a video file frame by frame.

    path : the video file.
    camera_id : name given to the frames (default ``"cam0"``).

    Frame timestamps are the presentation times stored in the file (seconds from its start). A file that ends
    well before the frame count in its header (a truncated copy, a recording cut off by a crash) raises
    :class:`CaptureError` at the first frame that cannot be decoded; a file whose header holds no count
    (written by a process that was killed) simply ends at its last decodable frame.
    """

    def __init__(self, path, *, camera_id="cam0"):
        super().__init__(camera_id=camera_id)
        self.path = Path(path)
        self._cap = None
        self._next = 0  # index of the frame the next read returns
        self._pending = None  # frame 0, decoded by open() to check the file

    @property
    def name(self):
        return str(self.path)

    def _open(self):
        path = self.path
        if not path.exists():
            raise CaptureError(path, "no such file")
        if path.is_dir():
            raise CaptureError(path, "is a folder, not a video file (a folder of images is an image sequence)")
        if not os.access(path, os.R_OK):
            raise CaptureError(path, "permission denied")
        cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
        if not cap.isOpened():
            cap.release()
            raise CaptureError(path, "not a video OpenCV can read (unknown container or codec, or not a video)")
        width = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        height = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        fps = cap.get(cv2.CAP_PROP_FPS)
        count = int(round(cap.get(cv2.CAP_PROP_FRAME_COUNT)))
        fourcc = fourcc_to_str(cap.get(cv2.CAP_PROP_FOURCC))
        ok, image = cap.read()
        if not ok or image is None or width <= 0 or height <= 0:
            cap.release()
            raise CaptureError(path, "contains no decodable video frames")
        self._cap = cap
        self._next = 0
        self._pending = self._make_frame(image, 0)
        return SourceProperties(
            kind="video", name=str(path), width=width, height=height,
            fps=fps if fps > 0 else float("nan"), frame_count=count if count > 0 else None,
            fourcc=fourcc, seekable=True,
        )

    def _make_frame(self, image, index):
        return Frame(image, index, self._cap.get(cv2.CAP_PROP_POS_MSEC) / 1000.0, self.camera_id)

    def _read(self):
        if self._pending is not None:
            frame, self._pending = self._pending, None
            self._next = frame.index + 1
            return frame
        index = self._next
        ok, image = self._cap.read()
        if not ok or image is None:
            count = self._properties.frame_count
            if count is not None and index < count - 1:
                raise CaptureError(self.path, f"frame {index} of {count} cannot be decoded (truncated or corrupt file)")
            return None
        self._next = index + 1
        return self._make_frame(image, index)

    def _seek(self, index):
        if self._pending is not None:
            if self._pending.index == index:
                return
            # the decoder is already one frame past the frame decoded by open()
            self._next = self._pending.index + 1
            self._pending = None
        if index == self._next:
            return
        ahead = index - self._next
        if 0 < ahead <= _FORWARD_DECODE_LIMIT:
            self._skip(ahead)
            return
        self._cap.set(cv2.CAP_PROP_POS_FRAMES, index)
        landed = int(round(self._cap.get(cv2.CAP_PROP_POS_FRAMES)))
        if landed == index:
            self._next = index
            return
        # the demuxer could not seek exactly (e.g. a file without an index): decode from the start instead
        logger.info("%s: seeking to frame %d landed on %d; decoding from the start instead", self.path, index, landed)
        self._cap.release()
        self._cap = cv2.VideoCapture(str(self.path), cv2.CAP_FFMPEG)
        if not self._cap.isOpened():
            raise CaptureError(self.path, "cannot be reopened for seeking")
        self._next = 0
        self._skip(index)

    def _skip(self, n):
        for _ in range(n):
            if not self._cap.grab():
                break  # past the end: the next read returns None (or reports truncation)
            self._next += 1

    def _close(self):
        if self._cap is not None:
            self._cap.release()
        self._cap = None
        self._pending = None
        self._next = 0
