"""Intrinsic calibration from views of a board: detect it in frames, keep a well-spread subset of views,
run ``cv2.calibrateCamera`` and say how good the result is.

    views, size, examined = collect_views(frames, spec, step=5)
    result = calibrate_views(views, size, spec, frames_examined=examined)
    print(result.summary())

The quality report has the RMS reprojection error, how much of the image the board corners covered, how far
the board was tilted, and warnings (PuppetcamWarning, also kept in ``result.warnings``) when the views are too
few or too alike to pin down the focal length. With fewer than 15 views the 6th-order radial term k3 is fixed
at zero, since few views cannot tell it from k1 and k2.
"""

from __future__ import annotations

import logging
import math
import warnings
from dataclasses import dataclass

import cv2
import numpy as np

from .. import PuppetcamWarning
from ..capture.frames import Frame
from ..model.camera import Intrinsics, default_intrinsics
from .board import BoardSpec

logger = logging.getLogger(__name__)

MIN_CORNERS = 6  # corners a view needs to count
MIN_VIEWS = 4  # calibrateCamera needs a few views of a plane
GOOD_VIEWS = 10  # fewer than this gets a warning
FIX_K3_BELOW = 15  # fewer views than this: k3 is fixed at 0
MIN_COVERAGE = 0.5  # fraction of the image grid cells the corners should reach
MIN_TILT_DEG = 20.0  # some view should be tilted at least this much
HIGH_RMS_PX = 1.0
COVERAGE_GRID = (8, 6)


@dataclass(frozen=True)
class BoardView:
    """The board found in one frame. image_points : (N, 2) pixels; object_points : (N, 3) board frame,
    metres; ids : (N,) corner ids (row-major inner corners). N is 0 when the board was not found."""

    frame_index: int
    image_points: np.ndarray
    object_points: np.ndarray
    ids: np.ndarray

    @property
    def n(self):
        return len(self.ids)


def _empty_view(frame_index):
    return BoardView(frame_index, np.zeros((0, 2)), np.zeros((0, 3)), np.zeros(0, dtype=np.int64))


class BoardDetector:
    """Finds ``spec``'s corners in images (ChArUco: ``CharucoDetector.detectBoard`` and
    ``board.matchImagePoints``; chessboard: ``findChessboardCornersSB``)."""

    def __init__(self, spec):
        if not isinstance(spec, BoardSpec):
            raise ValueError(f"spec must be a BoardSpec, got {type(spec).__name__}")
        self.spec = spec
        if spec.kind == "charuco":
            self.board = spec.cv_board()
            self._detector = cv2.aruco.CharucoDetector(self.board)

    def detect(self, image, frame_index=0):
        """BoardView of ``image`` ((H, W, 3) BGR or (H, W) grey uint8); empty when not found or too few corners."""
        image = np.asarray(image)
        if image.ndim == 3:
            grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        elif image.ndim == 2:
            grey = image
        else:
            raise ValueError(f"image must be (H, W, 3) or (H, W), got shape {image.shape}")
        if self.spec.kind == "charuco":
            corners, ids, _, _ = self._detector.detectBoard(grey)
            if corners is None or ids is None or len(ids) < MIN_CORNERS:
                return _empty_view(frame_index)
            if self.board.checkCharucoCornersCollinear(ids):
                return _empty_view(frame_index)
            obj, img = self.board.matchImagePoints(corners, ids)
            return BoardView(frame_index, img.reshape(-1, 2).astype(float), obj.reshape(-1, 3).astype(float),
                             ids.ravel().astype(np.int64))
        found, corners = cv2.findChessboardCornersSB(grey, self.spec.inner_corners,
                                                     flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
        if not found:
            return _empty_view(frame_index)
        return BoardView(frame_index, corners.reshape(-1, 2).astype(float), self.spec.object_points(),
                         np.arange(self.spec.n_corners, dtype=np.int64))


def collect_views(frames, spec, *, step=1, max_frames=None, progress=None):
    """Detect the board in every ``step``-th of ``frames`` (Frame objects or images).

    progress : called as ``progress(examined, found)`` after each examined frame.
    Returns (views with the board found, image size (width, height), number of frames examined).
    """
    if int(step) < 1:
        raise ValueError(f"step must be >= 1, got {step!r}")
    detector = BoardDetector(spec)
    views, size, examined = [], None, 0
    for i, item in enumerate(frames):
        if i % step:
            continue
        if max_frames is not None and examined >= max_frames:
            break
        image, index = (item.image, item.index) if isinstance(item, Frame) else (np.asarray(item), i)
        this_size = (image.shape[1], image.shape[0])
        if size is None:
            size = this_size
        elif this_size != size:
            raise ValueError(f"frame {index} is {this_size[0]}x{this_size[1]}, earlier frames are {size[0]}x{size[1]}")
        view = detector.detect(image, index)
        examined += 1
        if view.n:
            views.append(view)
        if progress is not None:
            progress(examined, len(views))
    if size is None:
        raise ValueError("no frames to calibrate from")
    return views, size, examined


# -- how varied the views are -------------------------------------------------------------------------------------
def view_features(views, size):
    """Per view: centre (x, y) and scale as fractions of the image, and the board normal's (x, y) under a
    default-intrinsics pose. ndarray, shape (V, 5)."""
    w, h = size
    guess = default_intrinsics(w, h)
    feats = np.zeros((len(views), 5))
    for k, v in enumerate(views):
        pts = v.image_points
        hull = cv2.convexHull(pts.astype(np.float32))
        feats[k, 0] = pts[:, 0].mean() / w
        feats[k, 1] = pts[:, 1].mean() / h
        feats[k, 2] = math.sqrt(max(cv2.contourArea(hull), 1.0) / (w * h))
        ok, rvec, _ = cv2.solvePnP(v.object_points, pts, guess.K, None, flags=cv2.SOLVEPNP_IPPE)
        if ok:
            R, _ = cv2.Rodrigues(rvec)
            feats[k, 3:] = R[:2, 2]
    return feats


def select_views(views, size, *, max_views=40):
    """Keep at most ``max_views`` views spread over image position, board size in the image and tilt
    (greedy farthest-point selection from the view with most corners). Order is preserved."""
    if max_views < MIN_VIEWS:
        raise ValueError(f"max_views must be >= {MIN_VIEWS}, got {max_views!r}")
    if len(views) <= max_views:
        return list(views)
    feats = view_features(views, size)
    counts = np.array([v.n for v in views], float)
    chosen = [int(np.argmax(counts))]
    dist = np.linalg.norm(feats - feats[chosen[0]], axis=1)
    weight = 0.5 + 0.5 * counts / counts.max()  # prefer views with more corners among equally distant ones
    while len(chosen) < max_views:
        k = int(np.argmax(dist * weight))
        chosen.append(k)
        dist = np.minimum(dist, np.linalg.norm(feats - feats[k], axis=1))
    return [views[k] for k in sorted(chosen)]


def coverage_grid(views, size, grid=COVERAGE_GRID):
    """Which cells of a ``grid`` (columns, rows) of the image hold a detected corner: bool, shape (rows, columns)."""
    w, h = size
    hit = np.zeros((grid[1], grid[0]), bool)
    for v in views:
        cx = np.clip((v.image_points[:, 0] / w * grid[0]).astype(int), 0, grid[0] - 1)
        cy = np.clip((v.image_points[:, 1] / h * grid[1]).astype(int), 0, grid[1] - 1)
        hit[cy, cx] = True
    return hit


def coverage(views, size, grid=COVERAGE_GRID):
    """Fraction of a ``grid`` (columns, rows) of image cells holding at least one detected corner."""
    return float(coverage_grid(views, size, grid).mean())


# -- calibration ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CalibrationResult:
    """intrinsics : the calibrated camera. rms_px : RMS reprojection error over all corners used.
    per_view_rms_px : (V,); frame_indices : (V,) frames of the views used. std_px : (4,) standard deviations of
    fx, fy, cx, cy. coverage : fraction of image cells reached by corners. max_tilt_deg : largest board tilt
    among the views. frames_examined, views_found : how many frames were looked at and held the board.
    views_rejected : views dropped as outliers before the final fit. k3_fixed : k3 held at 0."""

    intrinsics: Intrinsics
    rms_px: float
    per_view_rms_px: np.ndarray
    frame_indices: np.ndarray
    std_px: np.ndarray
    coverage: float
    max_tilt_deg: float
    frames_examined: int
    views_found: int
    views_rejected: int
    k3_fixed: bool
    board: BoardSpec
    warnings: tuple

    def summary(self):
        K = self.intrinsics.K
        lines = [
            f"{len(self.frame_indices)} views used ({self.views_found} found in {self.frames_examined} frames"
            f"{f', {self.views_rejected} rejected' if self.views_rejected else ''}), "
            f"image {self.intrinsics.width}x{self.intrinsics.height}",
            f"RMS reprojection error {self.rms_px:.3f} px; corners cover {self.coverage * 100:.0f} % of the image; "
            f"board tilted up to {self.max_tilt_deg:.0f} deg",
            f"fx {K[0, 0]:.1f} fy {K[1, 1]:.1f} (+-{self.std_px[0]:.1f}, {self.std_px[1]:.1f}) px, "
            f"cx {K[0, 2]:.1f} cy {K[1, 2]:.1f} (+-{self.std_px[2]:.1f}, {self.std_px[3]:.1f}) px",
            "distortion " + " ".join(f"{c:.4f}" for c in self.intrinsics.dist)
            + (" (k3 fixed)" if self.k3_fixed else ""),
        ]
        lines += [f"warning: {w}" for w in self.warnings]
        return "\n".join(lines)


def _calibrate(views, size, flags):
    obj = [v.object_points.astype(np.float32).reshape(-1, 1, 3) for v in views]
    img = [v.image_points.astype(np.float32).reshape(-1, 1, 2) for v in views]
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-9)
    rms, K, dist, rvecs, tvecs, std_in, _, per_view = cv2.calibrateCameraExtended(
        obj, img, size, None, None, flags=flags, criteria=criteria)
    return float(rms), K, dist.ravel(), rvecs, std_in.ravel(), per_view.ravel()


def calibrate_views(views, size, spec, *, max_views=40, fix_k3=None, frames_examined=None, warn=True):
    """Calibrate from ``views`` (BoardView list) of images of ``size`` (width, height).

    fix_k3 : None chooses (fixed below 15 views), True/False forces. Views whose RMS error exceeds three times
    the median (and 1 px) are dropped once and the fit repeated. Raises ValueError with fewer than 4 views.
    """
    views = [v for v in views if v.n >= MIN_CORNERS]
    if len(views) < MIN_VIEWS:
        raise ValueError(f"the board was found in only {len(views)} frames; calibration needs at least "
                         f"{MIN_VIEWS} views (15-40 varied views give a reliable result)")
    used = select_views(views, size, max_views=max_views)
    k3_fixed = len(used) < FIX_K3_BELOW if fix_k3 is None else bool(fix_k3)
    flags = cv2.CALIB_FIX_K3 if k3_fixed else 0
    rms, K, dist, rvecs, std, per_view = _calibrate(used, size, flags)
    bad = per_view > max(3.0 * float(np.median(per_view)), 1.0)
    rejected = int(bad.sum())
    if rejected and len(used) - rejected >= MIN_VIEWS:
        logger.info("dropping %d outlier views (RMS %s px)", rejected, np.round(per_view[bad], 2))
        used = [v for v, b in zip(used, bad) if not b]
        rms, K, dist, rvecs, std, per_view = _calibrate(used, size, flags)
    else:
        rejected = 0
    tilts = [math.degrees(math.acos(min(1.0, abs(cv2.Rodrigues(r)[0][2, 2])))) for r in rvecs]
    cov = coverage(used, size)
    notes = []
    if len(used) < GOOD_VIEWS:
        notes.append(f"only {len(used)} usable views; record 15-40 views with the board in different places")
    if cov < MIN_COVERAGE:
        notes.append(f"the board corners reached only {cov * 100:.0f} % of the image; move the board into the "
                     "corners and edges too (distortion is strongest there)")
    if max(tilts) < MIN_TILT_DEG:
        notes.append(f"the views are too alike: the board was never tilted more than {max(tilts):.0f} deg; "
                     "tilt it 30-45 deg in different directions, or the focal length is poorly determined")
    if rms > HIGH_RMS_PX:
        notes.append(f"RMS reprojection error {rms:.2f} px is high (motion blur, a bent board, a wrong board "
                     "description, or autofocus changing during the recording)")
    if warn:
        for note in notes:
            warnings.warn(note, PuppetcamWarning, stacklevel=2)
    w, h = size
    intrinsics = Intrinsics(K, dist, int(w), int(h), calibrated=True)
    return CalibrationResult(
        intrinsics=intrinsics, rms_px=rms, per_view_rms_px=np.asarray(per_view, float),
        frame_indices=np.array([v.frame_index for v in used], dtype=np.int64), std_px=np.asarray(std[:4], float),
        coverage=cov, max_tilt_deg=float(max(tilts)), frames_examined=int(frames_examined or len(views)),
        views_found=len(views), views_rejected=rejected, k3_fixed=k3_fixed, board=spec, warnings=tuple(notes),
    )
