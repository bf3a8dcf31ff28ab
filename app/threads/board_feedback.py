"""Live board feedback for the camera calibration dialog: a detection thread that always works on the newest
frame, and the (Qt-free) collection of calibration views with the guidance shown to the user.

:class:`BoardFeedback` is a QThread with a one-frame mailbox: :meth:`BoardFeedback.submit` replaces whatever
frame is waiting, so frames that arrive while a detection runs are dropped, never queued. Each result is
emitted as a :class:`Detection` holding the QImage to paint (built in the thread, like the capture worker's
pictures) and the view's spread features (``puppetcam.calibration.intrinsics.view_features``, the measure
``select_views`` spreads the views by), so the GUI thread only compares a few numbers.

:class:`ViewCollector` keeps the views taken: automatically when the board shows enough corners, is held still
and differs enough from every view already taken; or on request.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass

import numpy as np
from PyQt6.QtCore import QThread, pyqtSignal

from puppetcam.calibration.intrinsics import (COVERAGE_GRID, MIN_CORNERS, MIN_TILT_DEG, BoardDetector, BoardView,
                                              coverage, coverage_grid, view_features)

from ..widgets.overlay import to_qimage

RECOMMENDED_VIEWS = 20
MIN_DISTANCE = 0.1  # feature distance to every view taken (about 10 % of the image, or 6 deg of tilt)
STILL_PX = 2.0  # median corner motion since the previous detection for the board to count as held still
# the image's ninths as (row, column) of a 3x3 split, corners first: the order the guidance names them
REGIONS = {(0, 0): "top left", (0, 2): "top right", (2, 0): "bottom left", (2, 2): "bottom right", (0, 1): "top",
           (1, 0): "left", (1, 2): "right", (2, 1): "bottom", (1, 1): "centre"}


@dataclass(frozen=True)
class Detection:
    """One detection: the frame's index and loop, its picture (QImage), image size (width, height), the
    BoardView (n == 0 when not found), its spread features (5,) (None when not found), the detection time and
    the ``tag`` the frame was submitted with."""

    frame_index: int
    loops: int
    picture: object
    size: tuple
    view: BoardView
    features: np.ndarray | None
    elapsed_ms: float
    tag: object = None


class BoardFeedback(QThread):
    """Detects ``spec``'s board in the newest submitted frame, off the GUI thread; ``detected(Detection)``."""

    detected = pyqtSignal(object)

    def __init__(self, spec, parent=None):
        super().__init__(parent)
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._frame = None
        self._spec = spec
        self.busy = False
        self.done = 0  # detections emitted
        self.dropped = 0  # frames replaced before they were looked at

    def submit(self, image, frame_index=0, loops=0, tag=None):
        """Look at ``image`` (BGR uint8) next; a frame still waiting is dropped. ``tag`` comes back in the
        Detection (the dialog tags frames with the camera and board, to ignore results that are out of date)."""
        with self._lock:
            if self._frame is not None:
                self.dropped += 1
            self._frame = (image, int(frame_index), int(loops), tag)
        self._wake.set()

    def set_board(self, spec):
        """Detect ``spec`` from the next frame on."""
        with self._lock:
            self._spec = spec

    def stop(self):
        """End the thread and wait for it (a detection takes milliseconds)."""
        self._stop.set()
        self._wake.set()
        if self.isRunning():
            self.wait()

    def run(self):
        detector = None
        while not self._stop.is_set():
            self._wake.wait(0.5)
            with self._lock:
                self._wake.clear()
                frame, self._frame = self._frame, None
                spec = self._spec
            if frame is None or self._stop.is_set():
                continue
            if detector is None or detector.spec != spec:
                detector = BoardDetector(spec)
            image, index, loops, tag = frame
            self.busy = True
            t0 = time.perf_counter()
            view = detector.detect(image, index)
            size = (image.shape[1], image.shape[0])
            feats = view_features([view], size)[0] if view.n else None
            elapsed = (time.perf_counter() - t0) * 1000.0
            picture = to_qimage(image)
            self.busy = False
            self.done += 1
            self.detected.emit(Detection(index, loops, picture, size, view, feats, elapsed, tag))


def board_motion_px(a, b):
    """Median displacement (px) of the corners two BoardViews share; NaN when they share none."""
    common, ia, ib = np.intersect1d(a.ids, b.ids, return_indices=True)
    if not len(common):
        return math.nan
    return float(np.median(np.linalg.norm(a.image_points[ia] - b.image_points[ib], axis=1)))


def _tilt_deg(features):
    return math.degrees(math.asin(min(1.0, float(np.hypot(features[3], features[4])))))


class ViewCollector:
    """The views collected for one camera and board. min_corners : corners a view needs to be taken
    automatically (default a third of the board's, at least MIN_CORNERS)."""

    def __init__(self, spec, *, min_corners=None, min_distance=MIN_DISTANCE, still_px=STILL_PX,
                 recommended=RECOMMENDED_VIEWS):
        self.spec = spec
        self.min_corners = int(min_corners or max(MIN_CORNERS, spec.n_corners // 3))
        self.min_distance = float(min_distance)
        self.still_px = float(still_px)
        self.recommended = int(recommended)
        self.clear()

    def clear(self):
        self.views, self._features, self.size = [], [], None

    def __len__(self):
        return len(self.views)

    def novelty(self, features):
        """Feature distance from ``features`` to the nearest view taken (inf when none is)."""
        if not self._features:
            return math.inf
        return float(np.min(np.linalg.norm(np.asarray(self._features) - features, axis=1)))

    def add(self, detection):
        """Take ``detection``'s view (refused, False, without MIN_CORNERS corners or for another image size)."""
        if detection.view.n < MIN_CORNERS or (self.size is not None and detection.size != self.size):
            return False
        self.size = detection.size
        self.views.append(detection.view)
        self._features.append(detection.features)
        return True

    def offer(self, detection, previous):
        """Take the view automatically if it has enough corners, is held still (compared with ``previous``,
        the detection before it) and is new. Returns (taken, motion px)."""
        motion = self.motion(detection, previous)
        if detection.view.n < self.min_corners or not motion <= self.still_px:
            return False, motion
        if self.novelty(detection.features) < self.min_distance:
            return False, motion
        return self.add(detection), motion

    @staticmethod
    def motion(detection, previous):
        """Corner motion since ``previous`` (NaN when it is not a recent frame of the same pass with the board)."""
        if previous is None or not previous.view.n or previous.loops != detection.loops \
                or not 0 < detection.frame_index - previous.frame_index <= 10:
            return math.nan
        return board_motion_px(detection.view, previous.view)

    # -- what the views cover ----------------------------------------------------------------------------------
    def hit_grid(self, grid=COVERAGE_GRID):
        """(rows, columns) bool: the image cells holding a corner of a view taken (as ``coverage`` counts)."""
        if self.size is None:
            return np.zeros((grid[1], grid[0]), bool)
        return coverage_grid(self.views, self.size, grid)

    def coverage(self):
        return coverage(self.views, self.size) if self.views else 0.0

    def max_tilt_deg(self):
        return max((_tilt_deg(f) for f in self._features), default=0.0)

    def uncovered_regions(self):
        """Names of the image's ninths (corners first) less than half covered."""
        hit = self.hit_grid()
        rows, cols = hit.shape
        out = []
        for (r, c), name in REGIONS.items():
            cells = hit[r * rows // 3:(r + 1) * rows // 3, c * cols // 3:(c + 1) * cols // 3]
            if cells.mean() < 0.5:
                out.append(name)
        return out

    def guidance(self, detection, motion):
        """What the user should do next, from the newest detection and the views taken."""
        if detection is None:
            return "waiting for frames from this camera"
        n = detection.view.n
        if not n:
            return "no board found: show the whole board to the camera"
        if n < self.min_corners:
            return f"only {n} of {self.spec.n_corners} corners: bring the whole board into view"
        if math.isfinite(motion) and motion > self.still_px:
            return "hold still"
        regions = self.uncovered_regions()
        if len(self) >= self.recommended and self.coverage() >= 0.5:
            return "enough views: press Calibrate"
        if len(self) >= 3 and self.max_tilt_deg() < MIN_TILT_DEG:
            return "tilt the board 30-45 deg, in different directions"
        if self.novelty(detection.features) < self.min_distance:
            if regions:
                return "move the board to the uncovered corners: " + ", ".join(regions[:3])
            return "move or tilt the board to a new position"
        return "hold still to take this view"
