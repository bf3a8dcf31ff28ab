"""A PNG plot of a replay: RMS reprojection error and solver iterations per frame, keys and failures marked.

Drawn with OpenCV (no plotting dependency): two panels sharing the time axis, failed frames as red ticks,
keys as blue lines.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from ..fileio import atomic_write_bytes

_BG, _AXIS, _GRID, _TEXT = (255, 255, 255), (60, 60, 60), (225, 225, 225), (30, 30, 30)
_RMS, _ITER, _FAIL, _KEY = (180, 100, 20), (40, 140, 40), (40, 40, 220), (200, 140, 60)


def _panel(img, box, t, values, *, colour, label, t_range, key_times, failed, bars=False):
    x0, y0, x1, y1 = box
    cv2.rectangle(img, (x0, y0), (x1, y1), _AXIS, 1)
    finite = values[np.isfinite(values)]
    top = float(np.max(finite)) * 1.15 if finite.size and np.max(finite) > 0 else 1.0
    t0, t1 = t_range

    def px(ti, v):
        x = x0 + (ti - t0) / max(t1 - t0, 1e-9) * (x1 - x0)
        y = y1 - min(v, top) / top * (y1 - y0)
        return int(round(x)), int(round(y))

    for frac in (0.25, 0.5, 0.75):
        y = int(y1 - frac * (y1 - y0))
        cv2.line(img, (x0 + 1, y), (x1 - 1, y), _GRID, 1)
        cv2.putText(img, f"{frac * top:.2g}", (x0 - 44, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.38, _TEXT, 1, cv2.LINE_AA)
    for kt in key_times:
        x = px(kt, 0)[0]
        cv2.line(img, (x, y0 + 1), (x, y1 - 1), _KEY, 1)
    for ft in failed:
        x = px(ft, 0)[0]
        cv2.line(img, (x, y1 - 8), (x, y1 - 1), _FAIL, 2)
    pts = [px(ti, v) for ti, v in zip(t, values) if math.isfinite(v)]
    if bars:
        for x, y in pts:
            cv2.line(img, (x, y1 - 1), (x, y), colour, 1)
    elif len(pts) > 1:
        cv2.polylines(img, [np.array(pts, np.int32)], False, colour, 1, cv2.LINE_AA)
    cv2.putText(img, label, (x0 + 6, y0 + 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, colour, 1, cv2.LINE_AA)


def fit_plot(times_s, rms_px, iterations, *, failed=None, key_times=(), title="", size=(960, 420)):
    """The plot as a BGR image. times_s, rms_px, iterations : (F,); failed : (F,) bool."""
    t = np.asarray(times_s, dtype=float)
    rms = np.asarray(rms_px, dtype=float)
    it = np.asarray(iterations, dtype=float)
    if not (t.shape == rms.shape == it.shape) or t.ndim != 1:
        raise ValueError(f"times_s, rms_px and iterations must be equal 1-D arrays, got {t.shape}, {rms.shape}, "
                         f"{it.shape}")
    failed = np.zeros(t.shape, bool) if failed is None else np.asarray(failed, bool)
    w, h = size
    img = np.full((h, w, 3), _BG, np.uint8)
    t_range = (float(t.min()), float(t.max())) if t.size else (0.0, 1.0)
    left, right, top, gap, bottom = 60, w - 20, 34, 24, h - 34
    mid = (top + bottom) // 2
    common = {"t_range": t_range, "key_times": key_times, "failed": t[failed]}
    _panel(img, (left, top, right, mid - gap // 2), t, rms, colour=_RMS, label="RMS reprojection error (px)", **common)
    _panel(img, (left, mid + gap // 2, right, bottom), t, it, colour=_ITER, label="solver iterations", bars=True,
           **common)
    cv2.putText(img, title, (left, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.55, _TEXT, 1, cv2.LINE_AA)
    for frac in np.linspace(0, 1, 6):
        ti = t_range[0] + frac * (t_range[1] - t_range[0])
        x = int(left + frac * (right - left))
        cv2.putText(img, f"{ti:.1f}s", (x - 14, h - 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, _TEXT, 1, cv2.LINE_AA)
    cv2.putText(img, "blue lines: keys   red ticks: failed frames", (right - 300, 22), cv2.FONT_HERSHEY_SIMPLEX,
                0.42, _TEXT, 1, cv2.LINE_AA)
    return img


def write_png(path, image):
    """Write a BGR image as PNG atomically."""
    ok, data = cv2.imencode(".png", image)
    if not ok:
        raise OSError(f"{path}: could not encode the PNG")
    atomic_write_bytes(path, data.tobytes())
