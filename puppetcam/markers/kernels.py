"""Compiled inner loop of the detector: pixel statistics per (component, colour) pair in one sweep.

Only the bounding boxes of components large enough to matter are visited, so the cost follows the markers'
area, not the image's.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def pair_stats(labels, cc, boxes, comps, n_col):
    """Sums over the pixels of each listed component, split by colour label.

    labels : (H, W) uint8 colour labels (0 none); cc : (H, W) int32 component labels;
    boxes : (K, 4) int x, y, width, height of components ``comps`` (K,); n_col : number of labels + 1.
    Returns sums (K, n_col, 6) of (1, x, y, x*x, y*y, x*y) and boxes (K, n_col, 4) as x0, y0, x1, y1
    (inclusive; x0 > x1 where the pair has no pixel).
    """
    k_n = comps.shape[0]
    sums = np.zeros((k_n, n_col, 6))
    box = np.empty((k_n, n_col, 4), dtype=np.int64)
    for k in range(k_n):
        for c in range(n_col):
            box[k, c, 0] = 1 << 30
            box[k, c, 1] = 1 << 30
            box[k, c, 2] = -1
            box[k, c, 3] = -1
        comp = comps[k]
        bx, by, bw, bh = boxes[k, 0], boxes[k, 1], boxes[k, 2], boxes[k, 3]
        for y in range(by, by + bh):
            for x in range(bx, bx + bw):
                if cc[y, x] != comp:
                    continue
                c = labels[y, x]
                s = sums[k, c]
                s[0] += 1.0
                s[1] += x
                s[2] += y
                s[3] += x * x
                s[4] += y * y
                s[5] += x * y
                b = box[k, c]
                if x < b[0]:
                    b[0] = x
                if y < b[1]:
                    b[1] = y
                if x > b[2]:
                    b[2] = x
                if y > b[3]:
                    b[3] = y
    return sums, box
