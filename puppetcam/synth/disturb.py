"""What a webcam adds to a clean render: a cluttered room behind the figure, distractor colours, lens blur,
exposure and white-balance shifts, sensor noise and JPEG compression. Every random choice takes ``rng``."""

from __future__ import annotations

import colorsys
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class Degradation:
    """Camera effects applied to a rendered frame.

    gain : overall brightness factor; white_balance_rgb : per-channel gains; blur_sigma_px : Gaussian blur
    (optics and motion), 0 for none; noise_sigma : Gaussian sensor noise, standard deviation as a fraction of
    full scale; jpeg_quality : 1..100, or None for no compression.
    """

    gain: float = 1.0
    white_balance_rgb: tuple = (1.0, 1.0, 1.0)
    blur_sigma_px: float = 0.6
    noise_sigma: float = 0.008
    jpeg_quality: int | None = 90


def random_degradation(rng, *, strength=1.0):
    """A random webcam: gain 0.75..1.2, white balance +-10 %, blur 0.4..1.0 px, noise 0.5..1.5 % and JPEG
    quality 70..95, ranges scaled about the neutral camera by ``strength`` (0 gives the neutral camera)."""
    s = float(strength)
    return Degradation(
        gain=1.0 + s * rng.uniform(-0.25, 0.2),
        white_balance_rgb=tuple(1.0 + s * rng.uniform(-0.1, 0.1, 3)),
        blur_sigma_px=0.4 + s * rng.uniform(0.0, 0.6),
        noise_sigma=0.005 + s * rng.uniform(0.0, 0.01),
        jpeg_quality=int(rng.integers(70, 96)) if s > 0 else None,
    )


def _hsv_rgb(h_deg, s, v):
    return colorsys.hsv_to_rgb((h_deg % 360.0) / 360.0, s, v)


def clutter_background(width, height, rng, *, clutter=True, distractor_hues_deg=(), clear_centre=0.55, texture=True):
    """A room behind the figure: (H, W, 3) float32 RGB 0..1.

    A wall with a vertical gradient; with ``clutter``, dull furniture-coloured boxes, shelves and lines;
    for each hue in ``distractor_hues_deg``, saturated objects of that colour which a detector must reject:
    a large box (too big), a thin stripe (not round) and small specks (too small). Distractors and boxes
    keep out of the central ``clear_centre`` share of the frame, where the figure stands.
    """
    w, h = int(width), int(height)
    tint = _hsv_rgb(rng.uniform(0, 360), rng.uniform(0.03, 0.12), rng.uniform(0.55, 0.75))
    ramp = np.linspace(1.08, 0.85, h, dtype=np.float32)[:, None, None]
    img = np.ones((h, w, 3), np.float32) * np.array(tint, np.float32) * ramp
    cx0, cx1 = int(w * (0.5 - clear_centre / 2)), int(w * (0.5 + clear_centre / 2))

    def side_x(span):
        # an x range in the left or right margin
        if rng.random() < 0.5:
            x0 = int(rng.integers(0, max(cx0 - span, 1)))
        else:
            x0 = int(rng.integers(cx1, max(w - span, cx1 + 1)))
        return x0, min(x0 + span, w)

    if clutter:
        for _ in range(int(rng.integers(6, 12))):
            bw, bh = int(rng.integers(20, max(21, cx0))), int(rng.integers(20, h // 2))
            x0, x1 = side_x(bw)
            y0 = int(rng.integers(0, h - bh))
            col = _hsv_rgb(rng.uniform(0, 360), rng.uniform(0.05, 0.4), rng.uniform(0.2, 0.8))
            img[y0:y0 + bh, x0:x1] = col
        for _ in range(int(rng.integers(3, 7))):  # shelf edges and cables
            y = int(rng.integers(0, h))
            col = _hsv_rgb(rng.uniform(0, 360), rng.uniform(0.0, 0.3), rng.uniform(0.1, 0.9))
            cv2.line(img, (0, y), (w - 1, int(np.clip(y + rng.integers(-40, 40), 0, h - 1))), col,
                     int(rng.integers(1, 4)), cv2.LINE_AA)
    if clutter and texture:  # blotchy wall texture (costs video size)
        img += rng.normal(0.0, 0.01, (h // 8 + 1, w // 8 + 1, 1)).astype(np.float32).repeat(8, 0).repeat(8, 1)[:h, :w]
    for hue in distractor_hues_deg:
        col = _hsv_rgb(hue, 1.0, rng.uniform(0.7, 1.0))
        bw, bh = int(rng.integers(60, 110)), int(rng.integers(50, 90))  # far above any marker's area
        x0, x1 = side_x(bw)
        y0 = int(rng.integers(0, h - bh))
        img[y0:y0 + bh, x0:x1] = col
        x0, x1 = side_x(int(rng.integers(40, 90)))  # a stripe: long and thin
        y0 = int(rng.integers(0, h - 4))
        img[y0:y0 + 2, x0:x1] = col
        for _ in range(3):  # specks below the minimum area
            x0, _x1 = side_x(3)
            y0 = int(rng.integers(0, h - 2))
            img[y0:y0 + 2, x0:x0 + 2] = col
    return np.clip(img, 0.0, 1.0)


def degrade(rgb, rng, degradation: Degradation):
    """A clean render (H, W, 3) float RGB 0..1 as a webcam delivers it: (H, W, 3) uint8 BGR."""
    d = degradation
    img = np.asarray(rgb, np.float32)
    if d.blur_sigma_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), d.blur_sigma_px)
    img = img * (np.float32(d.gain) * np.asarray(d.white_balance_rgb, np.float32))
    if d.noise_sigma > 0:
        img = img + rng.standard_normal(img.shape, dtype=np.float32) * np.float32(d.noise_sigma)
    bgr = np.ascontiguousarray(np.clip(img[:, :, ::-1] * 255.0 + 0.5, 0, 255).astype(np.uint8))
    if d.jpeg_quality is not None:
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(d.jpeg_quality)])
        if not ok:
            raise ValueError("JPEG encoding failed")
        bgr = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    return bgr
