"""Camera pictures for the views, drawn off the GUI thread: the frame with the fit overlay (BGR), and the
QImage the view paints. QImage (unlike QPixmap) may be built outside the GUI thread, so the worker hands the
GUI finished pictures and the GUI thread only paints them. Qt is imported only by :func:`to_qimage`, so the
solver process can draw overlays without loading Qt.
"""

from __future__ import annotations

import cv2
import numpy as np

from puppetcam.export.overlay import draw_fit


def _hex_bgr(hex_colour):
    h = hex_colour.lstrip("#")
    return int(h[4:6], 16), int(h[2:4], 16), int(h[0:2], 16)


def missing_markers(puppet, points_px):
    """Names of the markers not found, for one camera: points_px (M, 2), NaN where missing."""
    return [puppet.marker_names[m] for m in range(len(puppet.marker_names)) if not np.isfinite(points_px[m]).all()]


def overlay_image(image, puppet, camera, fit, c, camera_id):
    """Camera ``c``'s frame annotated with the fit (BGR uint8), or the frame with the measured markers only
    when there is no fit for it. Missing markers are named in the caption line."""
    points = fit.points_px[c]
    r = fit.result
    missing = missing_markers(puppet, points)
    if not fit.failed and r is not None and r.pose is not None and r.views[c] is not None:
        res = r.residuals_px[c]
        rms = float(np.sqrt(np.nanmean(res ** 2))) if np.isfinite(res).any() else float("nan")
        img = draw_fit(image, puppet, camera, r.views[c], r.pose, measured_px=points, residuals_px=res,
                       label=f"{camera_id}  frame {fit.index}  RMS {rms:.2f} px")
    else:
        img = np.ascontiguousarray(image).copy()
        for m, i in enumerate(puppet.marker_joints):
            if np.isfinite(points[m]).all():
                x, y = (int(round(v)) for v in points[m])
                cv2.circle(img, (x, y), 5, _hex_bgr(puppet.joints[i].colour_hex), -1, cv2.LINE_AA)
        cv2.putText(img, f"{camera_id}  frame {fit.index}: no fit ({fit.reason[:50]})", (10, 24),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 255), 1, cv2.LINE_AA)
    if missing:
        text = "missing: " + ", ".join(missing)
        cv2.putText(img, text[:90], (10, img.shape[0] - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 255), 1,
                    cv2.LINE_AA)
    return img


def fit_picture(bgr, size):
    """``bgr`` resized to ``size`` (width, height), or as it is when ``size`` is None or already its size."""
    if size is None or (bgr.shape[1], bgr.shape[0]) == tuple(size) or min(size) < 1:
        return bgr
    shrink = size[0] < bgr.shape[1]
    return cv2.resize(bgr, tuple(int(v) for v in size), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)


def to_qimage(bgr):
    """A QImage owning a copy of a BGR uint8 image (H, W, 3), in Qt's native 32-bit RGB format: painting it needs
    no conversion, so the GUI thread's paint is a plain (scaled) blit. The conversion happens here, off the GUI
    thread, by OpenCV (which releases the GIL)."""
    from PyQt6.QtGui import QImage
    bgra = cv2.cvtColor(np.ascontiguousarray(bgr, dtype=np.uint8), cv2.COLOR_BGR2BGRA)
    h, w = bgra.shape[:2]
    return QImage(bgra.data, w, h, 4 * w, QImage.Format.Format_RGB32).copy()  # owns its pixels
