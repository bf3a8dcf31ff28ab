"""Drawing coloured discs at known sub-pixel positions, for the marker tests."""

import colorsys

import cv2
import numpy as np

SHIFT = 4  # cv2 drawing with 4 fractional bits: centres and radii to 1/16 px


def hue_bgr(hue_deg, s=1.0, v=1.0):
    r, g, b = colorsys.hsv_to_rgb((hue_deg % 360.0) / 360.0, s, v)
    return (int(round(b * 255)), int(round(g * 255)), int(round(r * 255)))


def hex_bgr(hex_colour):
    return (int(hex_colour[5:7], 16), int(hex_colour[3:5], 16), int(hex_colour[1:3], 16))


def draw_discs(shape, centres, colours_bgr, radius=7.0, background=(110, 120, 125)):
    """A BGR image with anti-aliased discs; centres (M, 2) may be NaN (not drawn)."""
    img = np.empty(shape + (3,), np.uint8)
    img[:] = background
    for (x, y), col in zip(centres, colours_bgr):
        if np.isfinite(x):
            cv2.circle(img, (int(round(x * 16)), int(round(y * 16))), int(round(radius * 16)), col, -1,
                       cv2.LINE_AA, SHIFT)
    return img


def grid_centres(n, rng, *, width=640, height=480, spacing=60.0):
    """``n`` well separated sub-pixel centres on a jittered grid: (n, 2)."""
    cols = int((width - 80) // spacing)
    k = np.arange(n)
    x = 50 + (k % cols) * spacing + rng.uniform(-0.5, 0.5, n)
    y = 60 + (k // cols) * spacing + rng.uniform(-0.5, 0.5, n)
    return np.stack([x, y], axis=1)


def puppet_discs(puppet, rng, **kw):
    """(image, centres) with each of the puppet's markers drawn in its colour."""
    centres = grid_centres(len(puppet.marker_joints), rng)
    cols = [hex_bgr(puppet.joints[i].colour_hex) for i in puppet.marker_joints]
    return draw_discs((480, 640), centres, cols, **kw), centres
