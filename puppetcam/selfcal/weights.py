"""How much to trust each detected marker: noise scales by how much of the marker's rim showed, read off the fit.

A marker a limb partly covers is found by the circle through its visible rim, which is worse than a whole disc's
centroid (and its error leans the same way wherever the same limb covers it, which a bundle adjustment would
read as geometry). How much worse depends on the camera, the lighting and the markers, so no constant is assumed:
after a first fit, the residuals are grouped by the detector's rim coverage and each group's noise is measured
(a robust scale), relative to the best group's. The fit is then run again with each point weighted by its
group's inverse scale (variance components, as in classical geodetic adjustment).
"""

from __future__ import annotations

import math

import numpy as np

# Coverage groups (the share of a marker's rim the detector saw): structure, not tuning: the scales themselves come
# from the data. A group with fewer points than MIN_GROUP joins the next better one.
COVERAGE_EDGES = (0.0, 0.5, 0.7, 0.85, 0.95)
MIN_GROUP = 30
MEDIAN_CHI2_2 = 2.0 * math.log(2.0)  # the median of a chi-square with two degrees of freedom


def coverage_groups(coverage):
    """(n,) int group of each coverage value: 0 the least covered; NaN (not known) goes with the best group."""
    c = np.asarray(coverage, dtype=float)
    c = np.where(np.isfinite(c), c, 1.0)
    return np.searchsorted(np.asarray(COVERAGE_EDGES), c, side="right") - 1


def noise_scales(residuals_px, coverage):
    """Each point's noise relative to the best-seen points', from a fit's residuals.

    residuals_px : (n, 2) pixels; coverage : (n,) the rim coverage of each point's detection (NaN unknown).
    Returns (n,) scales >= 1: a group's robust RMS per coordinate over the best group's, never lower for less
    coverage (a group measured as better than a better-covered one is read as that group's luck). All ones
    when the best group is too small to measure.
    """
    r = np.asarray(residuals_px, dtype=float).reshape(-1, 2)
    groups = coverage_groups(coverage)
    n_groups = len(COVERAGE_EDGES)
    sq = np.sum(r * r, axis=1)
    sigma = np.full(n_groups, np.nan)
    pending = np.zeros(0, dtype=int)
    # from the best group down: a small group's points join the next worse group's until there are enough
    for g in range(n_groups - 1, -1, -1):
        members = np.concatenate([pending, np.flatnonzero(groups == g)])
        if len(members) >= MIN_GROUP:
            sigma[g] = math.sqrt(float(np.median(sq[members])) / MEDIAN_CHI2_2)
            pending = np.zeros(0, dtype=int)
        else:
            pending = members
    known = np.flatnonzero(np.isfinite(sigma))
    if known.size == 0 or not sigma[known[-1]] > 0:
        return np.ones(len(r))
    best = sigma[known[-1]]
    # a group too small to measure takes the next better group's scale; then never better than a better group
    filled = np.empty(n_groups)
    last = best
    for g in range(n_groups - 1, -1, -1):
        last = sigma[g] if np.isfinite(sigma[g]) else last
        filled[g] = last
    filled = np.maximum.accumulate(filled[::-1])[::-1]
    return np.maximum(filled[groups] / best, 1.0)
