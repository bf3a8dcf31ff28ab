"""Frames from a video file (anything OpenCV's FFmpeg backend reads: avi, mp4, mkv, webm, ...), with
frame-exact seeking, that cannot hang or repeat itself on a damaged file.

Finite by construction:

- a frame's index comes from its presentation time (``round(t * fps)``) and only grows between seeks: a frame
  whose time says it is not later than the last one gets the next index, so no frame index is delivered twice
  and a frame lost in the middle shows as a gap;
- no index reaches the *frame bound*: the container's frame count when it gives one, else the most frames the
  file's size can hold (``size / 8``: not even an AVI chunk header fits in fewer bytes);
- a read that fails is retried a few times (OpenCV already skips undecodable packets within one read), then the
  file is over;
- a decoded frame of another size or type than the file's is skipped (see :attr:`FrameSource.skipped`).
"""

from __future__ import annotations

import logging
import math
import os
from pathlib import Path

import cv2
import numpy as np

from .frames import Frame, SourceProperties
from .source import CaptureError, FrameSource

logger = logging.getLogger(__name__)

_FORWARD_DECODE_LIMIT = 30  # seeking this few frames ahead decodes forward instead of asking the demuxer
MIN_FRAME_BYTES = 8  # the smallest a stored frame can be: an AVI chunk header with no data
MAX_FAILED_READS = 16  # failed reads in a row that end a file (each read already skips up to 64 bad packets)
FPS_RANGE = (1.0, 1000.0)  # a header rate outside it is damage, not a camera: treated as unknown
_OPEN_ATTEMPTS = 8  # frames decoded at open to find one of the header's size


def fourcc_to_str(code):
    """OpenCV's integer FOURCC -> four characters ("" for 0 or non-printable codes)."""
    try:
        code = int(code)
    except (OverflowError, ValueError):  # NaN or inf from a damaged header
        return ""
    chars = "".join(chr((code >> (8 * i)) & 0xFF) for i in range(4))
    return chars if code > 0 and chars.isprintable() else ""


def frame_bound(count, size_bytes):
    """The number of frames a video can deliver: its container's ``count`` when that is a plausible number
    (positive, finite, no more than the file's size allows), else ``size_bytes // MIN_FRAME_BYTES``. Returns
    (bound, count or None)."""
    by_size = max(1, int(size_bytes) // MIN_FRAME_BYTES)
    if isinstance(count, (int, float)) and math.isfinite(count) and 0.5 <= count <= by_size:
        count = int(round(count))
        return count, count
    return by_size, None


def _plausible_fps(fps):
    return fps if isinstance(fps, float) and math.isfinite(fps) and FPS_RANGE[0] <= fps <= FPS_RANGE[1] else math.nan


class VideoFileSource(FrameSource):
    """Read a video file frame by frame.

    path : the video file.
    camera_id : name given to the frames (default ``"cam0"``).

    Frame timestamps are the presentation times stored in the file (seconds from its start), made strictly
    increasing. A damaged frame is skipped (the next frame keeps its own index), and a file that ends before
    the frame count in its header (truncated, damaged at the end) ends there with :attr:`end_reason` saying so;
    ``properties.frame_count`` stays the header's count, so a reader can tell which frames are missing.
    A file whose header holds no count (written by a process that was killed) ends at its last decodable frame.
    """

    def __init__(self, path, *, camera_id="cam0"):
        super().__init__(camera_id=camera_id)
        self.path = Path(path)
        self._cap = None
        self._reset()

    def _reset(self):
        self._next = 0  # the lowest index the next decoded frame can have
        self._pending = None  # a decoded frame the next read returns (frame 0 from open, or where a seek landed)
        self._pending_from = 0  # the frames from here up to the pending one's index are known to be missing
        self._eof = False
        self._last_stamp = -math.inf
        self._bound = 0
        self._size = None
        self._fps = math.nan
        self._odd_sizes = []

    @property
    def name(self):
        return str(self.path)

    def _capture(self):
        cap = cv2.VideoCapture(str(self.path), cv2.CAP_FFMPEG)
        if not cap.isOpened():
            cap.release()
            return None
        return cap

    def _open(self):
        path = self.path
        if not path.exists():
            raise CaptureError(path, "no such file")
        if path.is_dir():
            raise CaptureError(path, "is a folder, not a video file (a folder of images is an image sequence)")
        if not os.access(path, os.R_OK):
            raise CaptureError(path, "permission denied")
        size_bytes = path.stat().st_size
        cap = self._capture()
        if cap is None:
            raise CaptureError(path, "not a video OpenCV can read (unknown container or codec, or not a video)")
        self._reset()
        self._cap = cap
        width, height = cap.get(cv2.CAP_PROP_FRAME_WIDTH), cap.get(cv2.CAP_PROP_FRAME_HEIGHT)
        self._fps = _plausible_fps(float(cap.get(cv2.CAP_PROP_FPS)))
        self._bound, count = frame_bound(cap.get(cv2.CAP_PROP_FRAME_COUNT), size_bytes)
        fourcc = fourcc_to_str(cap.get(cv2.CAP_PROP_FOURCC))
        header_size = (int(width), int(height)) if 0 < width < 1e5 and 0 < height < 1e5 else None
        first = self._first_frame(header_size)
        if first is None:
            self._close()
            raise CaptureError(path, "contains no decodable video frames")
        self._pending, self._pending_from = first, 0
        return SourceProperties(kind="video", name=str(path), width=self._size[0], height=self._size[1],
                                fps=self._fps, frame_count=count, fourcc=fourcc, seekable=True)

    def _first_frame(self, header_size):
        """The first good frame. Frames of another size than the header's are skipped, unless none of the
        first few has the header's size: then the header is what is damaged, and the frames' size is used."""
        self._size = header_size
        frame = self._next_frame(0, give_up_after=_OPEN_ATTEMPTS)
        if frame is not None or not self._odd_sizes:
            return frame
        size = max(set(self._odd_sizes), key=self._odd_sizes.count)
        logger.warning("%s: the header says %s but the frames are %dx%d; using the frames' size", self.path,
                       "no size" if header_size is None else f"{header_size[0]}x{header_size[1]}", *size)
        self._cap.release()
        self._cap = self._capture()
        if self._cap is None:
            return None
        self._skipped, self._skipped_count = [], 0
        self._next, self._eof, self._last_stamp, self._size = 0, False, -math.inf, size
        return self._next_frame(0)

    # -- decoding ---------------------------------------------------------------------------------------------
    def _place(self):
        """Index and timestamp of the frame just grabbed: from its presentation time when that is consistent,
        else the next index (never an index already passed, never past the bound)."""
        t = self._cap.get(cv2.CAP_PROP_POS_MSEC) / 1000.0
        t = t if math.isfinite(t) and abs(t) < 1e9 else None  # a damaged time can be anything
        fps = self._fps
        index, stamp = self._next, None
        if t is not None and math.isfinite(fps):
            k = math.floor(t * fps + 0.5)
            if self._next <= k < self._bound:
                index, stamp = k, t
        if stamp is None:
            stamp = index / fps if math.isfinite(fps) else (t if t is not None else 0.0)
        if not stamp > self._last_stamp:  # strictly increasing, whatever the file's timestamps say
            step = 1.0 / fps if math.isfinite(fps) else 1e-3
            stamp = self._last_stamp + step
        return index, stamp

    def _problem(self, ok, image):
        if not ok or not isinstance(image, np.ndarray):
            return "cannot be decoded"
        if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
            return f"decoded as a {image.dtype} array of shape {image.shape}, not a colour image"
        size = (image.shape[1], image.shape[0])
        if self._size is not None and size != self._size:
            self._odd_sizes.append(size)
            return f"is {size[0]}x{size[1]}, the video is {self._size[0]}x{self._size[1]}"
        return None

    def _next_frame(self, start, *, give_up_after=None):
        """Decode forward to the first good frame whose index is >= ``start`` (frames before it are only
        grabbed, not converted); None at the end of the file (or after ``give_up_after`` damaged frames).
        Every pass of the loop either advances the index or counts a failed read, so it ends."""
        failures = 0
        self._odd_sizes = []
        skipped = 0
        while not self._eof:
            if self._next >= self._bound:
                self._eof = True
                self._check_beyond_bound()
                break
            if not self._cap.grab():
                failures += 1
                if failures >= MAX_FAILED_READS:
                    self._eof = True
                continue
            failures = 0
            index, stamp = self._place()
            self._next = index + 1
            if index < start:
                continue
            ok, image = self._cap.retrieve()
            problem = self._problem(ok, image)
            if problem is not None:
                self._skip_frame(index, problem)
                skipped += 1
                if give_up_after is not None and skipped >= give_up_after:
                    return None
                continue
            if self._size is None:
                self._size = (image.shape[1], image.shape[0])
            self._last_stamp = stamp
            return Frame(image, index, stamp, self.camera_id)
        self._check_end()
        return None

    def _check_beyond_bound(self):
        props = self._properties
        if props is not None and props.frame_count is not None and self._cap.grab():
            logger.warning("%s: holds more frames than the %d its container gives; stopping there", self.path,
                           props.frame_count)

    def _check_end(self):
        props = self._properties
        count = props.frame_count if props is not None else None
        if count is not None and self._next < count:
            self._ended_early(f"frame {self._next} of {count} cannot be decoded: the file ends early "
                              "(truncated or damaged)")

    # -- the FrameSource interface ------------------------------------------------------------------------------
    def _read(self):
        if self._pending is not None:
            frame, self._pending = self._pending, None
            return frame
        return self._next_frame(self._next)

    def _seek(self, index):
        pending = self._pending
        if pending is not None and self._pending_from <= index <= pending.index:
            return  # the next good frame from ``index`` on is already decoded
        self._pending = None
        if index >= self._bound:
            self._next, self._eof = self._bound, True
            return
        if index == self._next and not self._eof:
            return
        ahead = index - self._next
        if 0 < ahead <= _FORWARD_DECODE_LIMIT and not self._eof:
            self._land(self._next_frame(index), index)
            return
        self._cap.set(cv2.CAP_PROP_POS_FRAMES, index)
        landed = self._cap.get(cv2.CAP_PROP_POS_FRAMES)
        self._last_stamp = -math.inf
        if landed == index:
            self._next, self._eof = index, False
            return
        # the demuxer could not seek exactly (e.g. a file without an index): decode from the start instead
        logger.info("%s: seeking to frame %d landed on %s; decoding from the start instead", self.path, index, landed)
        self._cap.release()
        self._cap = self._capture()
        if self._cap is None:
            raise CaptureError(self.path, "cannot be reopened for seeking")
        self._next, self._eof = 0, False
        self._land(self._next_frame(index), index)

    def _land(self, frame, index):
        self._pending, self._pending_from = frame, index

    def _close(self):
        if self._cap is not None:
            self._cap.release()
        self._cap = None
        self._reset()
