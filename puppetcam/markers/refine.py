"""A chosen blob's sub-pixel centre, in one compiled pass over the blob's box.

The blob's holes (the white specular highlight) are filled and it is grown into its shadowed rim: compression
strips the colour from the dark side of a shaded marker first (chroma is quantised in absolute steps), which
biases a plain centroid towards the light, so pixels next to the blob (within the 5x5 disc around it) that are
darker than 0.8 of its mean value, of roughly its hue and at least half the saturation gate are added back.
Then

- a whole disc: the mean of its pixel centres (the centroid);
- a covered one (a rod, a limb or a finger over part of it): the centre of the circle through its visible rim,
  the occluder's cut edges left out (:func:`puppetcam.markers.kernels.fit_rim_circle`), with a known radius
  (the tracker's expectation) a Hough vote when the free circle is off it. The centroid of a cut disc leans
  toward the part that shows, by up to half the radius; the rim's circle does not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .kernels import KNOWN_RADIUS_CHECK, fit_rim_circle, hough_centre


@njit(cache=True, nogil=True)
def _flood(mask, seen, sx, sy, stack):
    """4-connected flood of ``mask`` from (sx, sy), marking ``seen``."""
    h, w = mask.shape
    if not mask[sy, sx] or seen[sy, sx]:
        return
    top = 0
    stack[0, 0] = sx
    stack[0, 1] = sy
    seen[sy, sx] = True
    top = 1
    while top > 0:
        top -= 1
        x = stack[top, 0]
        y = stack[top, 1]
        for d in range(4):
            nx = x + (1 if d == 0 else -1 if d == 1 else 0)
            ny = y + (1 if d == 2 else -1 if d == 3 else 0)
            if 0 <= nx < w and 0 <= ny < h and mask[ny, nx] and not seen[ny, nx]:
                seen[ny, nx] = True
                stack[top, 0] = nx
                stack[top, 1] = ny
                top += 1


@njit(cache=True, nogil=True)
def refine_centre(labels, cc, hsv, pieces, box, loose, sat_gate, val_gate, whole, radius):
    """(cx, cy) in ``labels``' coordinates of the blob made of ``pieces``.

    labels, cc : (H, W) colour labels and component labels; hsv : (H, W, 3) uint8 (hue over the full byte);
    pieces : (P, 5) int64 rows of (component, colour label, seed x, seed y, alone); box : (4,) x0, y0, x1, y1
    inclusive around them; loose : (256,) bool, the hue bytes near the blob's colour; sat_gate, val_gate : the
    profile's pixel gates (bytes); whole : the blob is an uncovered disc (its centroid is its centre); radius :
    the marker's expected radius in pixels, <= 0 when unknown.
    """
    h, w = labels.shape
    X0 = max(box[0] - 2, 0)
    Y0 = max(box[1] - 2, 0)
    X1 = min(box[2] + 3, w)
    Y1 = min(box[3] + 3, h)
    bh, bw = Y1 - Y0, X1 - X0
    colour = pieces[0, 1]
    blob = np.zeros((bh, bw), dtype=np.bool_)
    stack = np.empty((bh * bw + 1, 2), dtype=np.int64)
    for p in range(pieces.shape[0]):
        comp = pieces[p, 0]
        part = np.zeros((bh, bw), dtype=np.bool_)
        for y in range(bh):
            for x in range(bw):
                part[y, x] = cc[Y0 + y, X0 + x] == comp and labels[Y0 + y, X0 + x] == colour
        if pieces[p, 4]:
            for y in range(bh):
                for x in range(bw):
                    if part[y, x]:
                        blob[y, x] = True
        else:  # the component holds other pieces of this colour too: keep the one at the seed
            _flood(part, blob, pieces[p, 2] - X0, pieces[p, 3] - Y0, stack)
    # fill the holes: what the background cannot reach from the box's edge
    outside = np.zeros((bh, bw), dtype=np.bool_)
    free = ~blob
    for x in range(bw):
        _flood(free, outside, x, 0, stack)
        _flood(free, outside, x, bh - 1, stack)
    for y in range(bh):
        _flood(free, outside, 0, y, stack)
        _flood(free, outside, bw - 1, y, stack)
    total = 0.0
    n = 0
    for y in range(bh):
        for x in range(bw):
            if not outside[y, x]:
                blob[y, x] = True
                total += hsv[Y0 + y, X0 + x, 2]
                n += 1
    if n == 0:
        return math.nan, math.nan
    # the rim: within the 5x5 disc around the blob, darker than 0.8 of its mean, saturated and of its hue
    dark = max(int(0.8 * total / n) - 1, 0)
    grown = blob.copy()
    for y in range(bh):
        for x in range(bw):
            if blob[y, x]:
                continue
            px = hsv[Y0 + y, X0 + x]
            if px[2] > dark or px[1] < sat_gate // 2 or px[2] < val_gate // 3 or not loose[px[0]]:
                continue
            near = False
            for dy in range(-2, 3):
                for dx in range(-2, 3):
                    if (abs(dx) == 2 and dy != 0) or (abs(dy) == 2 and dx != 0):
                        continue  # the corners of the 5x5 ellipse
                    yy, xx = y + dy, x + dx
                    if 0 <= yy < bh and 0 <= xx < bw and blob[yy, xx]:
                        near = True
            if near:
                grown[y, x] = True
    if not whole:
        xs = np.empty(2 * (bh + bw) + bh * bw // 4 + 16)
        ys = np.empty(xs.shape[0])
        k = 0
        for y in range(bh):
            for x in range(bw):
                if not grown[y, x]:
                    continue
                gx, gy = X0 + x, Y0 + y
                if gx <= 0 or gy <= 0 or gx >= w - 1 or gy >= h - 1:
                    continue  # the frame (or the region searched) cuts the marker here: no rim
                edge = (x == 0 or y == 0 or x == bw - 1 or y == bh - 1 or not grown[y, x - 1]
                        or not grown[y, x + 1] or not grown[y - 1, x] or not grown[y + 1, x])
                if edge and k < xs.shape[0]:
                    xs[k] = gx
                    ys[k] = gy
                    k += 1
        if k >= 8:
            fit = np.full(6, np.nan)
            fit_rim_circle(xs, ys, k, fit)
            if radius > 0 and np.isfinite(fit[2]) and abs(fit[2] - (radius - 0.5)) > KNOWN_RADIUS_CHECK * radius:
                cx, cy, used = hough_centre(xs, ys, k, radius - 0.5)  # rim pixels' centres: half a pixel in
                if used >= 5:
                    fit[0] = cx
                    fit[1] = cy
            if np.isfinite(fit[0]) and fit[3] >= 0.25:
                return fit[0], fit[1]
    sx = 0.0
    sy = 0.0
    m = 0
    for y in range(bh):
        for x in range(bw):
            if grown[y, x]:
                sx += X0 + x
                sy += Y0 + y
                m += 1
    return sx / m, sy / m


@njit(cache=True, nogil=True)
def refine_centres(labels, cc, hsv, rows, members, starts, loose, sat_gate, val_gate, whole, radius, out):
    """:func:`refine_centre` of K blobs in one call (the per-marker Python around it cost more than the pass).

    rows : (P, 9) int64 per piece (component, colour label, seed x, seed y, alone, box x0, y0, x1, y1);
    members : piece indices, blob k's being ``members[starts[k]:starts[k + 1]]``; loose : (colours, 256) bool;
    whole, radius : (K,); out : (K, 2) written with the centres.
    """
    for k in range(starts.shape[0] - 1):
        sel = members[starts[k]:starts[k + 1]]
        pieces = rows[sel, :5]
        box = np.empty(4, dtype=np.int64)
        box[0] = rows[sel, 5].min()
        box[1] = rows[sel, 6].min()
        box[2] = rows[sel, 7].max()
        box[3] = rows[sel, 8].max()
        out[k, 0], out[k, 1] = refine_centre(labels, cc, hsv, pieces, box, loose[pieces[0, 1] - 1], sat_gate,
                                             val_gate, whole[k], radius[k])


@dataclass(frozen=True)
class Pieces:
    """The pieces blobs are made of (see :meth:`puppetcam.markers.MarkerDetector._blobs`).

    cc : (H, W) int32 component labels; rows : (P, 9) int64 per piece (component, colour label, seed x, seed y,
    alone: the component's only piece of that colour, box x0, y0, x1, y1 inclusive); members : per blob the
    indices of its pieces (one, or several pieces of one marker on one circle).
    """

    cc: np.ndarray
    rows: np.ndarray
    members: tuple


class Refiner:
    """loose : (colours, 256) bool, hue bytes near each colour (1.5 tolerances); lower : the (h, s, v) gate."""

    def __init__(self, loose, lower):
        self.loose = np.ascontiguousarray(loose)
        self.lower = lower

    def centres(self, hsv, labels, pieces: Pieces, blobs, whole, radius):
        """(K, 2) centres in ``labels``' coordinates of the blobs ``blobs`` (K,) of ``pieces``; ``whole`` (K,)
        bool: the blob is an uncovered disc; ``radius`` (K,): each marker's expected radius in pixels (the
        tracker's, NaN unknown), which pins the circle of a covered one."""
        groups = [pieces.members[b] for b in blobs]
        starts = np.zeros(len(groups) + 1, dtype=np.int64)
        np.cumsum([len(g) for g in groups], out=starts[1:])
        members = np.array([i for g in groups for i in g], dtype=np.int64)
        r = np.where(np.isfinite(radius), radius, -1.0).astype(float)
        out = np.empty((len(groups), 2))
        refine_centres(labels, pieces.cc, hsv, pieces.rows, members, starts, self.loose, self.lower[1],
                       self.lower[2], np.asarray(whole, dtype=np.bool_), r, out)
        return out
