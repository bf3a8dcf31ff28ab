"""Pinhole camera intrinsics with OpenCV distortion, and the uncalibrated default.

Camera frame is OpenCV's: x right, y down, z forward. The solver works in *normalised* image coordinates
(undistorted, divided by focal length, the paper's "focal-length units") and scales residuals by the focal
length so that they read as pixels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

DEFAULT_HFOV_DEG = 60.0  # a typical USB webcam's horizontal field of view
# far outside any real camera, but where projection, undistortion and the solver stay well defined (a webcam has
# 500-2000 px; real lenses' coefficients stay within tens): see puppetcam/calibration/sanity.py
MAX_FOCAL_PX = 1e6
MAX_DISTORTION = 1e3
MAX_IMAGE_SIDE = 100_000


@dataclass(frozen=True)
class Intrinsics:
    """K : ndarray, shape (3, 3); dist : ndarray, shape (k,) OpenCV order (k1, k2, p1, p2[, k3...]);
    width, height : image size in pixels; calibrated : False for the default guess."""

    K: np.ndarray
    dist: np.ndarray
    width: int
    height: int
    calibrated: bool = True

    def __post_init__(self):
        K = np.asarray(self.K, dtype=float)
        dist = np.asarray(self.dist, dtype=float).ravel()
        if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
            raise ValueError(f"K must be a finite 3x3 camera matrix with positive focal lengths, got {self.K!r}")
        if K[0, 0] > MAX_FOCAL_PX or K[1, 1] > MAX_FOCAL_PX:
            raise ValueError(f"focal lengths must be at most {MAX_FOCAL_PX:g} px, got {K[0, 0]:g} and {K[1, 1]:g}")
        if dist.size not in (0, 4, 5, 8, 12, 14) or not np.all(np.isfinite(dist)):
            raise ValueError(f"dist must hold 0, 4, 5, 8, 12 or 14 finite OpenCV coefficients, got {dist.size}")
        if dist.size and np.abs(dist).max() > MAX_DISTORTION:
            raise ValueError(f"distortion coefficients must be within {MAX_DISTORTION:g}, got {np.abs(dist).max():g}")
        if not (0 < int(self.width) <= MAX_IMAGE_SIDE and 0 < int(self.height) <= MAX_IMAGE_SIDE):
            raise ValueError(f"image size must be 1..{MAX_IMAGE_SIDE} px a side, got {self.width}x{self.height}")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dist", dist)
        K.setflags(write=False)
        dist.setflags(write=False)

    @property
    def focal_px(self):
        """Geometric mean focal length: the scale from normalised units to pixels."""
        return math.sqrt(self.K[0, 0] * self.K[1, 1])

    @property
    def distorted(self):
        return bool(np.any(self.dist != 0.0))

    def normalise(self, points_px):
        """Pixel points -> undistorted normalised coordinates, NaN rows kept NaN.

        points_px : ndarray, shape (..., 2)  ->  ndarray, same shape
        """
        pts = np.asarray(points_px, dtype=float)
        K = self.K
        if not self.distorted:
            # NaN rows stay NaN through the affine map
            y = (pts[..., 1] - K[1, 2]) / K[1, 1]
            x = (pts[..., 0] - K[0, 2] - K[0, 1] * y) / K[0, 0]
            return np.stack([x, y], axis=-1)
        flat = pts.reshape(-1, 2)
        out = np.full_like(flat, np.nan)
        ok = np.all(np.isfinite(flat), axis=1)
        if ok.any():
            und = cv2.undistortPoints(flat[ok].reshape(-1, 1, 2), K, self.dist)
            out[ok] = und.reshape(-1, 2)
        return out.reshape(pts.shape)

    def project(self, X_cam):
        """Camera-frame points -> pixels with distortion; points behind the camera give NaN.

        X_cam : ndarray, shape (..., 3)  ->  ndarray, shape (..., 2)
        """
        X = np.asarray(X_cam, dtype=float)
        flat = X.reshape(-1, 3)
        out = np.full((flat.shape[0], 2), np.nan)
        ok = np.all(np.isfinite(flat), axis=1) & (flat[:, 2] > 1e-9)
        if ok.any():
            px, _ = cv2.projectPoints(flat[ok].reshape(-1, 1, 3), np.zeros(3), np.zeros(3), self.K,
                                      self.dist if self.distorted else None)
            out[ok] = px.reshape(-1, 2)
        return out.reshape(X.shape[:-1] + (2,))


def default_intrinsics(width: int, height: int, *, hfov_deg: float = DEFAULT_HFOV_DEG) -> Intrinsics:
    """The uncalibrated guess for a camera: principal point at the image centre, focal length from a horizontal
    field of view, square pixels, no distortion.

    Parameters
    ----------
    width, height : int
        The image size in pixels.
    hfov_deg : float, default 60
        The horizontal field of view in degrees (a webcam's is usually 55 to 78).

    Returns
    -------
    Intrinsics
        With ``calibrated`` False.

    Examples
    --------
    >>> import puppetcam
    >>> cam = puppetcam.default_intrinsics(640, 480)
    >>> round(float(cam.K[0, 0]), 1), cam.calibrated
    (554.3, False)
    """
    if not 1.0 < hfov_deg < 179.0:
        raise ValueError(f"hfov_deg must be between 1 and 179 degrees, got {hfov_deg}")
    f = 0.5 * width / math.tan(math.radians(hfov_deg) / 2.0)
    K = np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])
    return Intrinsics(K, np.zeros(5), int(width), int(height), calibrated=False)


def scale_intrinsics(intrinsics: Intrinsics, width, height) -> Intrinsics:
    """The intrinsics for the same camera delivering ``width`` x ``height`` images (the same field of view:
    the focal lengths and principal point scale with the image; distortion coefficients, in normalised units,
    stay)."""
    sx, sy = width / intrinsics.width, height / intrinsics.height
    K = np.array(intrinsics.K, dtype=float)
    K[0] *= sx
    K[1] *= sy
    # pixel centres: the principal point scales about the image's corner at (-0.5, -0.5)
    K[0, 2] = (intrinsics.K[0, 2] + 0.5) * sx - 0.5
    K[1, 2] = (intrinsics.K[1, 2] + 0.5) * sy - 0.5
    return Intrinsics(K, intrinsics.dist, int(width), int(height), calibrated=intrinsics.calibrated)
