"""The shapes a marker's pixels make besides a whole disc: pieces of one disc cut apart by an occluder (joined
back into one), and a disc smeared along a line by motion during the exposure (a capsule). Pure functions of
the per-piece statistics :mod:`.kernels` computes."""

from __future__ import annotations

import numpy as np

STREAK_ELONGATION = 0.8  # a smeared marker is at most this wide for its length (a rounder one is a disc)
STREAK_QUALITY = 0.5  # how much a smeared marker counts against a disc when a marker has both
STREAK_LENGTH_MAX = 5.0  # the straight part of a smear, in half widths


def streaks(sums, r_min, r_max):
    """Indices of the pieces shaped like a disc smeared along a line (a capsule): elongated, as wide as a marker,
    their second moment along the line what a capsule of that width and area has. Such a blob is a marker the
    puppet moved during the exposure."""
    a = sums[:, 0]
    mx, my = sums[:, 1] / a, sums[:, 2] / a
    vxx, vyy, vxy = sums[:, 3] / a - mx * mx, sums[:, 4] / a - my * my, sums[:, 5] / a - mx * my
    half, root = 0.5 * (vxx + vyy), np.sqrt(np.maximum(0.25 * (vxx - vyy) ** 2 + vxy ** 2, 0.0))
    l1, l2 = half + root, np.maximum(half - root, 1e-12)
    r = 1.9 * np.sqrt(l2)  # a capsule's half width from its spread across (between a disc's 2 and a band's 1.73)
    length = (a - np.pi * r ** 2) / (2.0 * r)  # the straight part, from the area
    # a smear longer than a few diameters has lost its colour to the background: a long band is no marker
    ok = (r >= r_min) & (r <= r_max) & (l2 < STREAK_ELONGATION ** 2 * l1) & (length >= 0.5 * r) \
        & (length <= STREAK_LENGTH_MAX * r)
    L = np.maximum(length, 0.0)
    # the capsule's second moment along its line: the band plus its two half-disc ends
    inertia = 2 * r * L ** 3 / 12.0 + 2.0 * (np.pi * r ** 4 / 8.0 + (2.0 / 3.0) * r ** 3 * L + np.pi * r ** 2 * L ** 2 / 8.0)
    expected = inertia / np.maximum(a, 1e-9)
    ok &= (l1 >= 0.8 * expected) & (l1 <= 1.25 * expected)
    return [int(i) for i in np.flatnonzero(ok)]


def join_pieces(members, xy, centre, radius, cover, areas, colour, hue_xy):
    """Join blobs of one colour lying on one circle (a marker cut in two or three by an occluder)."""
    cols, counts = np.unique(colour, return_counts=True)
    shared = cols[counts > 1]
    if not shared.size:
        return members, xy, centre, radius, cover, areas, colour, hue_xy
    parent = list(range(len(members)))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    joined = False
    for col in shared:
        idx = np.flatnonzero(colour == col)
        c, r, cv = centre[idx], radius[idx], cover[idx]
        rr = np.maximum(r[:, None], r[None, :])
        same = ((np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1]) <= 0.25 * rr + 1.0)
                & (np.abs(r[:, None] - r[None, :]) <= 0.25 * rr + 1.0) & (cv[:, None] + cv[None, :] <= 1.15))
        for u, v in zip(*np.nonzero(np.triu(same, 1))):
            parent[root(idx[u])] = root(idx[v])
            joined = True
    if not joined:
        return members, xy, centre, radius, cover, areas, colour, hue_xy
    groups = {}
    for i in range(len(members)):
        groups.setdefault(root(i), []).append(i)
    out = [[], [], [], [], [], [], [], []]
    for g in groups.values():
        w = areas[g] / areas[g].sum()
        out[0].append([mem for i in g for mem in members[i]])
        out[1].append(w @ xy[g])
        out[2].append(w @ centre[g])
        out[3].append(float(w @ radius[g]))
        out[4].append(float(cover[g].sum()))
        out[5].append(float(areas[g].sum()))
        out[6].append(int(colour[g[0]]))
        out[7].append(hue_xy[g].sum(axis=0))
    return (out[0], np.array(out[1]), np.array(out[2]), np.array(out[3]), np.array(out[4]), np.array(out[5]),
            np.array(out[6]), np.array(out[7]))
