"""Which blob is which joint's marker: per colour, the nearest blob to the joint's predicted position when the
tracker predicts one, else the best disc of the typical size; joints sharing a colour are assigned together
(:mod:`.assign`, which reports ambiguity). With predictions, a joint still missing may take a blob of a drifted
neighbouring hue right at its prediction, or its colour's one clear disc farther away; without, blobs far from
all the figure's other markers are dropped."""

from __future__ import annotations

import numpy as np

from .assign import assign_by_prediction
from .profile import hue_distance

EXPECTED_RADIUS_RANGE = (0.7, 1.45)  # how far a blob's radius may be from the tracker's expectation
TYPICAL_RADIUS_RANGE = (0.6, 1.8)  # without one: from the typical marker's in this image (depth varies)
RADIUS_SLACK_PX = 2.0  # a small marker's rim loses a pixel or two to its neighbours' colour fringes
FAR_QUALITY_MIN = 0.6  # a marker's only blob far from its prediction must be this clearly a disc
CLAIM_HUE_TOLERANCES = 2.0  # a blob of another colour at a joint's prediction may be its marker this far in hue
STRAY_SPREADS = 4.0  # a blob this many median distances from the figure's markers' median is not one of them,
STRAY_RADII = 25.0  # ... when it is also this many marker radii away,
STRAY_MIN_FOUND = 8  # ... and this many markers were found


def size_ok(radius, want, range_):
    """Whether blob radii ``radius`` fit a marker expected at ``want`` px: within ``range_`` (lo, hi) times it,
    or within RADIUS_SLACK_PX of it (small markers, where a pixel is a large share of the radius)."""
    lo, hi = range_
    return (radius >= np.minimum(lo * want, want - RADIUS_SLACK_PX)) & (radius <= np.maximum(hi * want,
                                                                                              want + RADIUS_SLACK_PX))


def typical_radius(blobs):
    """The median over colours of each colour's best blob's radius (a marker's expected size)."""
    if not len(blobs.colour):
        return 1.0
    order = np.lexsort((-blobs.roundness, blobs.colour))  # by colour, the roundest first
    first = order[np.r_[True, np.diff(blobs.colour[order]) != 0]]
    r = np.sort(blobs.radius_px[first])  # the median, without np.median's overhead on a handful of values
    return float(0.5 * (r[(len(r) - 1) // 2] + r[len(r) // 2]))


class MarkerChooser:
    """The choice for one profile and list of marker names; ``gate_px``/``margin_px`` as in
    :class:`~puppetcam.markers.detector.MarkerDetector`."""

    def __init__(self, profile, marker_names, *, gate_px, margin_px):
        self.marker_names = list(marker_names)
        self.gate_px = float(gate_px)
        self.margin_px = float(margin_px)
        self._rows = [np.array([self.marker_names.index(j) for j in c.joints]) for c in profile.colours]
        self._unique_joint = np.array([rows[0] if len(rows) == 1 else -1 for rows in self._rows])
        self._shared = [k for k, rows in enumerate(self._rows) if len(rows) > 1]
        self._colour_of_joint = [profile.colours[profile.colour_of(n)] for n in self.marker_names]

    def choose(self, blobs, pred, expected, conf, ambiguous):
        """Per joint the index of its blob (-1 for none); fills ``conf`` and ``ambiguous``."""
        chosen = np.full(len(self.marker_names), -1)
        if not len(blobs.xy):
            return chosen
        typical = typical_radius(blobs)
        colour, r, quality = blobs.colour, blobs.radius_px, blobs.roundness
        joint = self._unique_joint[colour]  # the joint wearing each blob's colour (-1: a shared colour)
        # a blob no marker of its colour could be: at the depth the tracker expects, or beside the others
        fits = size_ok(r, typical, TYPICAL_RADIUS_RANGE)
        if expected is not None:
            e = np.where(joint >= 0, expected[np.maximum(joint, 0)], np.nan)
            known = np.isfinite(e)
            fits[known] = size_ok(r[known], e[known], EXPECTED_RADIUS_RANGE)
        score = quality - np.abs(np.log(r / typical))
        if pred is not None:
            pj = np.where((joint >= 0)[:, None], pred[np.maximum(joint, 0)], np.nan)
            d = np.hypot(blobs.xy[:, 0] - pj[:, 0], blobs.xy[:, 1] - pj[:, 1])
            with_pred = np.isfinite(d)
        else:
            d = np.full(len(r), np.inf)
            with_pred = np.zeros(len(r), dtype=bool)
        cand = np.flatnonzero((joint >= 0) & fits)
        if cand.size:
            key = np.where(with_pred[cand], d[cand], -score[cand])  # the nearest, else the best disc
            order = cand[np.lexsort((key, colour[cand]))]
            first = np.r_[True, colour[order][1:] != colour[order][:-1]]
            counts = np.diff(np.r_[np.flatnonzero(first), len(order)])
            for pos, n in zip(np.flatnonzero(first), counts):
                b = order[pos]
                j = joint[b]
                if with_pred[b]:
                    if d[b] > self.gate_px:
                        continue
                    near = n > 1 and d[order[pos + 1]] - d[b] < self.margin_px
                    c = quality[b] * (0.5 if near else 1.0)
                else:
                    c = quality[b] / n
                chosen[j] = b
                conf[j] = min(1.0, c)
        for k in self._shared:
            sel = np.flatnonzero((colour == k) & fits)
            if sel.size == 0:
                continue
            rows = self._rows[k]
            p = pred[rows] if pred is not None else np.full((len(rows), 2), np.nan)
            result = assign_by_prediction(blobs.xy[sel], p, gate_px=self.gate_px, margin_px=self.margin_px)
            ambiguous[rows] = result.ambiguous
            for j, idx in zip(rows, result.index):
                if idx >= 0:
                    chosen[j] = sel[idx]
                    conf[j] = min(1.0, quality[sel[idx]])
        if pred is not None and (chosen < 0).any():
            self._claim_by_position(blobs, pred, expected, typical, chosen, conf, ambiguous)
            self._far_from_prediction(blobs, pred, expected, typical, chosen, conf)
        if pred is None:
            drop_strays(blobs.xy, chosen, conf, typical)
        return chosen

    def _far_from_prediction(self, blobs, pred, expected, typical, chosen, conf):
        """A joint with nothing near its prediction, of a colour no other joint wears, takes its colour's one
        clear disc in the region searched (the prediction may come from a pose that went wrong where one camera
        could not tell), with low confidence; the tracker checks it against the fit. Not a blob that sits where
        another joint is predicted."""
        free = self._free_blobs(blobs, chosen, expected, typical) & ((blobs.roundness >= FAR_QUALITY_MIN)
                                                                     | blobs.streak)
        if not free.any():
            return
        joint = self._unique_joint[blobs.colour]
        # a blob where another joint is predicted is that joint's, whatever its colour says
        d = np.hypot(blobs.xy[:, None, 0] - pred[None, :, 0], blobs.xy[:, None, 1] - pred[None, :, 1])
        d[np.arange(len(joint)), np.maximum(joint, 0)] = np.inf
        free &= ~np.any(np.nan_to_num(d, nan=np.inf) <= 0.5 * self.gate_px, axis=1)
        for j in np.flatnonzero((chosen < 0) & np.isfinite(pred[:, 0])):
            sel = np.flatnonzero(free & (joint == j))
            if sel.size == 1:
                chosen[j] = sel[0]
                conf[j] = 0.25 * blobs.roundness[sel[0]]

    def _free_blobs(self, blobs, chosen, expected, typical):
        """(K,) bool: blobs no joint took, of a size some missing joint of their colour could have."""
        free = np.ones(len(blobs.xy), dtype=bool)
        free[chosen[chosen >= 0]] = False
        joint = self._unique_joint[blobs.colour]
        want = np.full(len(free), typical)
        if expected is not None:
            e = np.where(joint >= 0, expected[np.maximum(joint, 0)], np.nan)
            want = np.where(np.isfinite(e), e, want)
        return free & size_ok(blobs.radius_px, want, EXPECTED_RADIUS_RANGE)

    def _claim_by_position(self, blobs, pred, expected, typical, chosen, conf, ambiguous):
        """A joint with no blob of its colour near its prediction takes an unclaimed blob of a neighbouring
        colour right there whose pixels' hue is near its own: white balance drifting in a take moves a hue
        across the line between two colours' windows before the hue adaptation has followed it."""
        if blobs.hue_deg is None:
            return
        missing = np.flatnonzero((chosen < 0) & ~ambiguous & np.isfinite(pred[:, 0]))
        if not missing.size:
            return
        taken = np.zeros(len(blobs.xy), dtype=bool)
        taken[chosen[chosen >= 0]] = True
        for j in missing:
            c = self._colour_of_joint[j]
            want = expected[j] if expected is not None and np.isfinite(expected[j]) else typical
            d = np.hypot(blobs.xy[:, 0] - pred[j, 0], blobs.xy[:, 1] - pred[j, 1])
            ok = (~taken & (d <= 0.5 * self.gate_px)
                  & (hue_distance(blobs.hue_deg, c.hue_deg) <= CLAIM_HUE_TOLERANCES * c.hue_tolerance_deg)
                  & size_ok(blobs.radius_px, want, EXPECTED_RADIUS_RANGE))
            if not ok.any():
                continue
            b = int(np.flatnonzero(ok)[np.argmin(d[ok])])
            chosen[j] = b
            conf[j] = 0.5 * min(1.0, blobs.roundness[b])
            taken[b] = True


def drop_strays(xy, chosen, conf, radius):
    """Without predictions, a joint's blob far from all the others is a marker-coloured thing elsewhere in the
    room (its own marker hidden), not a marker of this figure: the markers of one figure lie together. Far means
    beyond STRAY_SPREADS times the markers' median distance from their median and beyond STRAY_RADII marker
    radii (a figure stands about 40 of its markers' radii tall), judged only when most markers were found."""
    rows = np.flatnonzero(chosen >= 0)
    if len(rows) < STRAY_MIN_FOUND:
        return
    pts = xy[chosen[rows]]
    centre = np.median(pts, axis=0)
    d = np.hypot(pts[:, 0] - centre[0], pts[:, 1] - centre[1])
    spread = max(float(np.median(d)), 1.0)
    stray = rows[(d > STRAY_SPREADS * spread) & (d > STRAY_RADII * radius)]
    chosen[stray] = -1
    conf[stray] = 0.0
