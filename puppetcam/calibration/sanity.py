"""The ranges camera intrinsics read from a file must lie in, shared by every file that holds them (calibration
YAML, rig file, problem file, project).

The bounds are far outside any real camera but keep the numbers where OpenCV's projection and undistortion, and
the solver, stay well defined (the issue that set them: fx = 1e12 or a huge distortion made SQPnP raise):

- focal lengths in (0, 1e6] px: a webcam has 500-2000 px; 1e6 px is a 0.06 degree field of view at 1000 px wide;
- principal point and skew within 1e6 px;
- the matrix shaped like a camera matrix: ``K[1, 0] = 0`` and a last row ``0 0 1``;
- image sides of 1 to 100 000 px;
- each distortion coefficient within 1e3 in magnitude: the coefficients multiply powers of the normalised
  radius (about 1 at an image corner); real lenses, fisheyes fitted with the rational model included, stay
  within tens, and beyond 1e3 the model is dominated by its highest terms and undistortion no longer converges.
"""

from __future__ import annotations

import numpy as np

from ..model.camera import MAX_DISTORTION, MAX_FOCAL_PX, MAX_IMAGE_SIDE, Intrinsics

MAX_CENTRE_PX = 1e6
DIST_SIZES = (0, 4, 5, 8, 12, 14)


def check_intrinsics(r, K, dist, width, height, *, calibrated=True, where="", K_name="K", dist_name="dist"):
    """An :class:`~puppetcam.model.camera.Intrinsics` from values already read from a file, checked against the
    bounds above; FileFormatError (through the FieldReader ``r``) names ``where.K_name`` or ``where.dist_name``.

    K : ndarray, shape (3, 3), finite; dist : ndarray, any shape holding 0, 4, 5, 8, 12 or 14 finite numbers;
    width, height : int, already checked to be in 1..MAX_IMAGE_SIDE.
    """
    k_field, d_field = r.name(where, K_name), r.name(where, dist_name)
    K = np.asarray(K, dtype=float)
    if K.shape != (3, 3) or not np.all(np.isfinite(K)):
        raise r.fail(k_field, f"must be a finite 3x3 camera matrix, got shape {K.shape}")
    fx, fy = K[0, 0], K[1, 1]
    if not (0 < fx <= MAX_FOCAL_PX and 0 < fy <= MAX_FOCAL_PX):
        raise r.fail(k_field, f"focal lengths must be in (0, {MAX_FOCAL_PX:g}] px, got fx {fx:g}, fy {fy:g}")
    if max(abs(K[0, 1]), abs(K[0, 2]), abs(K[1, 2])) > MAX_CENTRE_PX:
        raise r.fail(k_field, f"principal point and skew must be within {MAX_CENTRE_PX:g} px, got cx {K[0, 2]:g}, "
                              f"cy {K[1, 2]:g}, skew {K[0, 1]:g}")
    if K[1, 0] != 0 or np.abs(K[2] - (0.0, 0.0, 1.0)).max() > 1e-9:
        raise r.fail(k_field, f"is not a camera matrix: K[1][0] must be 0 and the last row 0 0 1, got "
                              f"{K[1, 0]:g} and {K[2, 0]:g} {K[2, 1]:g} {K[2, 2]:g}")
    dist = np.asarray(dist, dtype=float).ravel()
    if dist.size not in DIST_SIZES:
        raise r.fail(d_field, f"must hold {', '.join(map(str, DIST_SIZES))} OpenCV coefficients, got {dist.size}")
    if not np.all(np.isfinite(dist)) or (dist.size and np.abs(dist).max() > MAX_DISTORTION):
        raise r.fail(d_field, f"coefficients must be finite and within {MAX_DISTORTION:g}, got "
                              f"{np.abs(dist).max():g}")
    with r.checking(where):
        return Intrinsics(K, dist, int(width), int(height), calibrated=bool(calibrated))


def read_intrinsics(r, doc, where="", *, K="K", dist="dist", width="width", height="height",
                    calibrated="calibrated"):
    """The intrinsics held by the JSON object ``doc`` (fields named by the keyword arguments; ``dist`` may be
    missing or null: no distortion; ``calibrated`` defaults to true). FileFormatError names the field."""
    K_ = r.array(doc, K, where, shape=(3, 3))
    d = r.array(doc, dist, where, shape=(None,), default=np.zeros(0))
    w = r.integer(doc, width, where, lo=1, hi=MAX_IMAGE_SIDE)
    h = r.integer(doc, height, where, lo=1, hi=MAX_IMAGE_SIDE)
    cal = r.boolean(doc, calibrated, where, default=True) if calibrated else True
    return check_intrinsics(r, K_, d, w, h, calibrated=cal, where=where, K_name=K, dist_name=dist)
