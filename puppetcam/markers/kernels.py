"""Compiled inner loops of the detector: per piece of a colour, pixel statistics and a circle fitted to its rim,
in one sweep over the boxes of the components large enough to matter (the cost follows the markers' area, not
the image's).

Pieces are 4-connected sets of one colour within a component, found by a flood fill, so a piece never mixes
two markers' pixels. The circle fit is what lets a *partly covered* marker through: an occluder (a rod, another limb, a finger)
only ever removes part of a disc, so the rim pixels that remain lie on the marker's circle and the cut edges lie
inside it. :func:`fit_rim_circle` fits a circle algebraically, drops the points well inside it and fits again,
until the set settles; how much of the circle's circumference the kept points cover (``coverage``) and how
many points lie outside it say how disc-like the blob is, whatever the renderer or camera.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

N_STATS = 9  # (1, x, y, x*x, y*y, x*y, rim points, cos hue, sin hue)
FIT_ITERATIONS = 8
KNOWN_RADIUS_CHECK = 0.1  # refit with the known radius when the free fit is off by more than this share


@njit(cache=True, nogil=True)
def _solve3(a, b):
    """x of a (3, 3) @ x = b (3,) by Cramer's rule; NaN when singular."""
    det = (a[0, 0] * (a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]) - a[0, 1] * (a[1, 0] * a[2, 2] - a[1, 2] * a[2, 0])
           + a[0, 2] * (a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]))
    out = np.full(3, np.nan)
    scale = abs(a[0, 0]) * abs(a[1, 1]) * abs(a[2, 2]) + 1e-300
    if abs(det) < 1e-12 * scale:
        return out
    for k in range(3):
        m = a.copy()
        for i in range(3):
            m[i, k] = b[i]
        out[k] = (m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1]) - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
                  + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0])) / det
    return out


@njit(cache=True, nogil=True)
def fit_rim_circle(xs, ys, n, out):
    """Fit a circle to the rim points xs[:n], ys[:n] (pixel centres), ignoring points well inside it.

    Writes out[:] = (cx, cy, r, coverage, outside, inliers): the centre and radius of the circle through the
    rim pixels' centres (the edge itself lies about half a pixel further out), the share of the circumference
    the kept points cover (0..1), the share of points more than twice the tolerance outside it, and the
    number of points on it. NaN centre and radius when no circle fits.
    """
    for k in range(6):
        out[k] = np.nan
    if n < 5:
        return
    keep = np.ones(n, dtype=np.bool_)
    a = np.zeros((3, 3))
    b = np.zeros(3)
    cx = cy = r = np.nan
    # centre the coordinates: the normal equations are then well conditioned
    mx = 0.0
    my = 0.0
    for i in range(n):
        mx += xs[i]
        my += ys[i]
    mx /= n
    my /= n
    for _ in range(FIT_ITERATIONS):
        a[:] = 0.0
        b[:] = 0.0
        used = 0
        for i in range(n):
            if not keep[i]:
                continue
            x = xs[i] - mx
            y = ys[i] - my
            z = x * x + y * y
            a[0, 0] += x * x
            a[0, 1] += x * y
            a[0, 2] += x
            a[1, 1] += y * y
            a[1, 2] += y
            a[2, 2] += 1.0
            b[0] -= x * z
            b[1] -= y * z
            b[2] -= z
            used += 1
        if used < 5:
            return
        a[1, 0] = a[0, 1]
        a[2, 0] = a[0, 2]
        a[2, 1] = a[1, 2]
        s = _solve3(a, b)
        if not np.isfinite(s[0]):
            return
        ccx = -0.5 * s[0]
        ccy = -0.5 * s[1]
        rr = ccx * ccx + ccy * ccy - s[2]
        if rr <= 0.0:
            return
        cx, cy, r = ccx, ccy, math.sqrt(rr)
        tol = max(0.75, 0.06 * r)
        changed = False
        for i in range(n):
            d = math.hypot(xs[i] - mx - cx, ys[i] - my - cy) - r
            k = d >= -tol  # a point well inside the circle is a cut edge, not rim
            if k != keep[i]:
                keep[i] = k
                changed = True
        if not changed:
            break
    tol = max(0.75, 0.06 * r)
    bins = min(max(int(2.0 * math.pi * r / 2.0), 8), 36)
    hit = np.zeros(bins, dtype=np.bool_)
    outside = 0
    on = 0
    for i in range(n):
        dx = xs[i] - mx - cx
        dy = ys[i] - my - cy
        d = math.hypot(dx, dy) - r
        if d > 2.0 * tol:
            outside += 1
        if abs(d) <= tol:
            on += 1
            k = int((math.atan2(dy, dx) + math.pi) / (2.0 * math.pi) * bins)
            hit[min(k, bins - 1)] = True
    covered = 0
    for k in range(bins):
        if hit[k]:
            covered += 1
    out[0] = cx + mx
    out[1] = cy + my
    out[2] = r
    out[3] = covered / bins
    out[4] = outside / n
    out[5] = on


@njit(cache=True, nogil=True)
def piece_stats(labels, cc, hue, boxes, comps, min_area):
    """Statistics of each *piece* of the listed components: a piece is a 4-connected set of pixels of one colour
    label inside one component (so touching markers of different colours, and stray pixels of a colour
    elsewhere in the component, stay apart).

    labels : (H, W) uint8 colour labels (0 none); cc : (H, W) int32 component labels; hue : (H, W) uint8 hue
    (the full byte range, OpenCV's HSV_FULL); boxes : (K, 4) int x, y, width, height of components ``comps``
    (K,); pieces under ``min_area`` pixels are left out.
    Returns
      info (P, 5) int64: component index k (into ``comps``), colour label, a seed pixel x, y of the piece, and 1
        when it is the component's only piece of its colour (0 when the component holds others);
      sums (P, 9): (1, x, y, x*x, y*y, x*y, rim points, cos hue, sin hue) over the piece's pixels;
      box (P, 4) int64: x0, y0, x1, y1 inclusive;
      circle (P, 6): :func:`fit_rim_circle` of the piece's rim pixels (a pixel with a 4-neighbour outside the
        piece), leaving out pixels on the image's border (there the frame cuts the marker: no rim).
    """
    h, w = labels.shape
    cos_t = np.cos((np.arange(256) + 0.5) * 2.0 * np.pi / 256.0)
    sin_t = np.sin((np.arange(256) + 0.5) * 2.0 * np.pi / 256.0)
    cap = 64
    info = np.empty((cap, 5), dtype=np.int64)
    per_colour = np.zeros(256, dtype=np.int64)
    sums = np.zeros((cap, N_STATS))
    box = np.empty((cap, 4), dtype=np.int64)
    circle = np.full((cap, 6), np.nan)
    n_out = 0
    for k in range(comps.shape[0]):
        comp = comps[k]
        first_out = n_out
        per_colour[:] = 0
        bx, by, bw, bh = boxes[k, 0], boxes[k, 1], boxes[k, 2], boxes[k, 3]
        seen = np.zeros((bh, bw), dtype=np.bool_)
        stack = np.empty((bw * bh, 2), dtype=np.int64)
        rx = np.empty(bw * bh)
        ry = np.empty(bw * bh)
        for y0 in range(by, by + bh):
            for x0 in range(bx, bx + bw):
                if seen[y0 - by, x0 - bx] or cc[y0, x0] != comp:
                    continue
                c = labels[y0, x0]
                if c == 0:
                    continue
                # flood the piece from (x0, y0)
                st = np.zeros(N_STATS)
                b0, b1, b2, b3 = x0, y0, x0, y0
                top = 0
                stack[0, 0] = x0
                stack[0, 1] = y0
                seen[y0 - by, x0 - bx] = True
                top = 1
                nr = 0
                while top > 0:
                    top -= 1
                    x = stack[top, 0]
                    y = stack[top, 1]
                    st[0] += 1.0
                    st[1] += x
                    st[2] += y
                    st[3] += x * x
                    st[4] += y * y
                    st[5] += x * y
                    st[7] += cos_t[hue[y, x]]
                    st[8] += sin_t[hue[y, x]]
                    b0 = min(b0, x)
                    b1 = min(b1, y)
                    b2 = max(b2, x)
                    b3 = max(b3, y)
                    rim = False
                    for d in range(4):
                        nx = x + (1 if d == 0 else -1 if d == 1 else 0)
                        ny = y + (1 if d == 2 else -1 if d == 3 else 0)
                        if nx < 0 or ny < 0 or nx >= w or ny >= h:
                            continue
                        if cc[ny, nx] != comp or labels[ny, nx] != c:
                            rim = True
                            continue
                        if nx < bx or ny < by or nx >= bx + bw or ny >= by + bh:
                            continue
                        if not seen[ny - by, nx - bx]:
                            seen[ny - by, nx - bx] = True
                            stack[top, 0] = nx
                            stack[top, 1] = ny
                            top += 1
                    if rim and 0 < x < w - 1 and 0 < y < h - 1:
                        rx[nr] = x
                        ry[nr] = y
                        nr += 1
                st[6] = nr
                per_colour[c] += 1
                if st[0] < min_area:
                    continue
                if n_out == cap:
                    cap *= 2
                    info2 = np.empty((cap, 5), dtype=np.int64)
                    sums2 = np.zeros((cap, N_STATS))
                    box2 = np.empty((cap, 4), dtype=np.int64)
                    circle2 = np.full((cap, 6), np.nan)
                    info2[:n_out] = info[:n_out]
                    sums2[:n_out] = sums[:n_out]
                    box2[:n_out] = box[:n_out]
                    circle2[:n_out] = circle[:n_out]
                    info, sums, box, circle = info2, sums2, box2, circle2
                info[n_out, 0] = k
                info[n_out, 1] = c
                info[n_out, 2] = x0
                info[n_out, 3] = y0
                sums[n_out] = st
                box[n_out, 0] = b0
                box[n_out, 1] = b1
                box[n_out, 2] = b2
                box[n_out, 3] = b3
                if nr >= 5:
                    fit_rim_circle(rx, ry, nr, circle[n_out])
                n_out += 1
        for i in range(first_out, n_out):
            info[i, 4] = 1 if per_colour[info[i, 1]] == 1 else 0
    return info[:n_out], sums[:n_out], box[:n_out], circle[:n_out]


@njit(cache=True, nogil=True)
def fit_centre_known_radius(xs, ys, n, cx, cy, r):
    """The centre of a circle of known radius ``r`` through the rim points xs[:n], ys[:n], from (cx, cy):
    Gauss-Newton on the distances to the circle, the points well inside it (cut edges) left out. With the radius
    known, a short arc of rim fixes the centre well. Returns (cx, cy, points used)."""
    tol = max(0.75, 0.06 * r)
    used = 0
    for _ in range(FIT_ITERATIONS):
        a00 = a01 = a11 = b0 = b1 = 0.0
        used = 0
        for i in range(n):
            dx = xs[i] - cx
            dy = ys[i] - cy
            dist = math.hypot(dx, dy)
            d = dist - r
            if d < -tol or d > 3.0 * tol or dist < 1e-9:
                continue
            jx = -dx / dist
            jy = -dy / dist
            a00 += jx * jx
            a01 += jx * jy
            a11 += jy * jy
            b0 -= jx * d
            b1 -= jy * d
            used += 1
        det = a00 * a11 - a01 * a01
        if used < 5 or det < 1e-9:
            return cx, cy, 0
        sx = (a11 * b0 - a01 * b1) / det
        sy = (a00 * b1 - a01 * b0) / det
        cx += sx
        cy += sy
        if sx * sx + sy * sy < 1e-6:
            break
    return cx, cy, used


@njit(cache=True, nogil=True)
def hough_centre(xs, ys, n, r):
    """The centre of the circle of radius ``r`` through the most rim points xs[:n], ys[:n]: every point votes for
    the centres ``r`` from it (a Hough transform on a half-pixel grid), the best voted cell is refined by
    :func:`fit_centre_known_radius`. A cut edge, however long, votes for centres spread along a curve, while
    the arc that remains votes for one. Returns (cx, cy, votes) or NaNs."""
    step = 0.5
    x_lo, x_hi, y_lo, y_hi = xs[0], xs[0], ys[0], ys[0]
    for i in range(n):
        x_lo = min(x_lo, xs[i])
        x_hi = max(x_hi, xs[i])
        y_lo = min(y_lo, ys[i])
        y_hi = max(y_hi, ys[i])
    x_lo -= r + 1.0
    y_lo -= r + 1.0
    nx = int((x_hi + r + 1.0 - x_lo) / step) + 1
    ny = int((y_hi + r + 1.0 - y_lo) / step) + 1
    if nx * ny > 4_000_000:
        return np.nan, np.nan, 0
    acc = np.zeros((ny, nx), dtype=np.int32)
    stamp = np.full((ny, nx), -1, dtype=np.int32)
    k_n = max(16, int(2.0 * math.pi * r / step))
    for i in range(n):
        for k in range(k_n):
            a = 2.0 * math.pi * k / k_n
            gx = int((xs[i] + r * math.cos(a) - x_lo) / step + 0.5)
            gy = int((ys[i] + r * math.sin(a) - y_lo) / step + 0.5)
            if 0 <= gx < nx and 0 <= gy < ny and stamp[gy, gx] != i:
                stamp[gy, gx] = i
                acc[gy, gx] += 1
    # the peak of votes summed over 3x3 cells (a point's votes land in one of two neighbouring cells)
    best, bx, by = -1, 0, 0
    for gy in range(1, ny - 1):
        for gx in range(1, nx - 1):
            v = 0
            for dy in range(-1, 2):
                for dx in range(-1, 2):
                    v += acc[gy + dy, gx + dx]
            if v > best:
                best, bx, by = v, gx, gy
    if best <= 0:
        return np.nan, np.nan, 0
    cx, cy, used = fit_centre_known_radius(xs, ys, n, x_lo + bx * step, y_lo + by * step, r)
    return cx, cy, used
