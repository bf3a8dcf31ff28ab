"""Find each coloured marker in a BGR image: one pass of whole-image OpenCV operations, then small vectors.

1. BGR -> HSV (hue over the full byte range), a 256-entry lookup table maps hue to a colour label,
   ``inRange`` gates out pixels too grey (saturation) or too dark (value): one label image for all colours.
2. A 3x3 morphological close fills small holes (noise, small specular highlights, which are white and so
   gated out).
3. One ``connectedComponentsWithStats`` over all colours, then one compiled sweep (:mod:`.kernels`) over
   the boxes of the components big enough to matter sums pixels and moments per (component, colour) pair,
   so touching markers of different colours stay apart. Area and roundness checks run on those sums as
   arrays; the centroid is the mean of the blob's pixel centres after filling its highlight hole and growing
   it into its shadowed rim (see ``_refine``).
4. Per colour, the blobs passing the area and roundness checks are given to its joints: the nearest to the
   joint's predicted position (within ``gate_px``) when the caller passes predictions, else the roundest;
   several joints sharing a colour are assigned by :mod:`puppetcam.markers.assign`, which reports ambiguity.

With predictions and ``roi_margin_px`` the pass runs only over the box around the predicted points.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import cv2
import numpy as np

from .assign import assign_by_prediction
from .image import check_image
from .kernels import pair_stats
from .profile import ColourProfile, hue_distance

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Blobs:
    """Candidate blobs that passed the checks. xy : (K, 2) centroids in image pixels; area_px, roundness : (K,);
    colour : (K,) int, index into the profile's colours."""

    xy: np.ndarray
    area_px: np.ndarray
    roundness: np.ndarray
    colour: np.ndarray


def _no_blobs():
    return Blobs(np.zeros((0, 2)), np.zeros(0), np.zeros(0), np.zeros(0, int))


@dataclass(frozen=True)
class Detection:
    """Detected markers, rows in the detector's ``marker_names`` order.

    points_px : ndarray, shape (M, 2), NaN where not found; confidence : (M,), 0..1 (0 where not found);
    area_px : (M,) blob areas (NaN where not found); ambiguous : (M,) bool, shared-colour joints left out because
    the assignment was not decidable; label_mask : (H, W) uint8, 0 for no colour else colour index + 1 (the
    cleaned label image, zero outside the region of interest); blobs : every candidate that passed the checks.
    """

    points_px: np.ndarray
    confidence: np.ndarray
    area_px: np.ndarray
    ambiguous: np.ndarray
    label_mask: np.ndarray
    blobs: Blobs
    roi: tuple

    @property
    def found(self):
        return np.isfinite(self.points_px[:, 0])


class MarkerDetector:
    """A detector compiled from a colour profile for a puppet's markers.

    marker_names : the puppet's marker joints in row order (``puppet.marker_names``); the profile must colour
        exactly these. close_px : size of the closing kernel (0 for none). gate_px : how far a blob may be from
        a joint's predicted position. margin_px : see :func:`puppetcam.markers.assign.assign_by_prediction`.
    """

    def __init__(self, profile, marker_names, *, close_px=3, gate_px=25.0, margin_px=3.0):
        if not isinstance(profile, ColourProfile):
            raise ValueError(f"profile must be a ColourProfile, got {type(profile).__name__}")
        profile.check_joints(marker_names)
        if close_px < 0 or gate_px <= 0:
            raise ValueError(f"close_px must be >= 0 and gate_px > 0, got {close_px}, {gate_px}")
        self.profile = profile
        self.marker_names = tuple(marker_names)
        self.gate_px = float(gate_px)
        self.margin_px = float(margin_px)
        self._kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (close_px, close_px)) if close_px > 1 else None
        hue = (np.arange(256) + 0.5) * 360.0 / 256.0
        lut = np.zeros(256, np.uint8)
        best = np.full(256, np.inf)
        for k, c in enumerate(profile.colours):
            d = hue_distance(hue, c.hue_deg)
            take = (d <= c.hue_tolerance_deg) & (d < best)
            lut[take] = k + 1
            best[take] = d[take]
        self._lut = lut
        self._loose = np.stack([hue_distance(hue, c.hue_deg) <= 1.5 * c.hue_tolerance_deg for c in profile.colours])
        self._k5 = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
        self._lower = (0, int(round(profile.saturation_min * 255)), int(round(profile.value_min * 255)))
        self._rows = [np.array([self.marker_names.index(j) for j in c.joints]) for c in profile.colours]

    def classify(self, image):
        """The cleaned label image (H, W) uint8: 0 no colour, k + 1 for colour k."""
        return self._classify(image)[0]

    def _classify(self, image):
        hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV_FULL)
        gate = cv2.inRange(hsv, self._lower, (255, 255, 255))
        labels = cv2.bitwise_and(cv2.LUT(cv2.extractChannel(hsv, 0), self._lut), gate)
        if self._kernel is not None:
            labels = cv2.morphologyEx(labels, cv2.MORPH_CLOSE, self._kernel)
        return labels, hsv

    def _refine(self, hsv, labels, pieces, b, colour):
        """Sub-pixel centroid of blob ``b``: the mean of its pixel centres after filling its holes (the white
        specular highlight) and growing it into its shadowed rim.

        Compression strips the colour from the dark side of a shaded marker first (chroma is quantised in
        absolute steps), which biases a plain centroid towards the light. Pixels next to the blob that are
        darker than 0.8 of its mean, of roughly its hue and at least half the saturation gate are added back.
        """
        cc, comps, boxes = pieces
        x0, y0, x1, y1 = boxes[b]
        h, w = hsv.shape[:2]
        X0, Y0, X1, Y1 = max(x0 - 2, 0), max(y0 - 2, 0), min(x1 + 3, w), min(y1 + 3, h)
        blob = ((cc[Y0:Y1, X0:X1] == comps[b]) & (labels[Y0:Y1, X0:X1] == colour + 1)).view(np.uint8)
        contours, _ = cv2.findContours(blob, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        if len(contours) == 1 and len(contours[0]) > 2:
            blob = np.zeros_like(blob)
            cv2.drawContours(blob, contours, -1, 1, -1)
        c = hsv[Y0:Y1, X0:X1]
        value = c[:, :, 2]
        # the rim candidates: dark enough to be the shadowed side, bright and saturated enough to be colour
        lo = (0, self._lower[1] // 2, self._lower[2] // 3)
        hi = (255, 255, max(int(0.8 * cv2.mean(value, blob)[0]) - 1, 0))
        rim = cv2.bitwise_and(cv2.inRange(c, lo, hi), cv2.dilate(blob, self._k5))
        grow = (rim > 0) & self._loose[colour][c[:, :, 0]]
        mom = cv2.moments((blob.astype(bool) | grow).view(np.uint8), binaryImage=True)
        return X0 + mom["m10"] / mom["m00"], Y0 + mom["m01"] / mom["m00"]

    def _roi(self, shape, predicted, margin):
        h, w = shape[:2]
        if predicted is None or margin is None:
            return 0, 0, w, h
        ok = np.isfinite(predicted).all(axis=1)
        if not ok.all():  # a joint with no prediction could be anywhere: search the whole image
            return 0, 0, w, h
        x0, y0 = np.floor(predicted.min(axis=0) - margin).astype(int)
        x1, y1 = np.ceil(predicted.max(axis=0) + margin).astype(int) + 1
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
        if x1 <= x0 or y1 <= y0:
            return 0, 0, 0, 0
        return int(x0), int(y0), int(x1), int(y1)

    def blobs(self, labels, offset=(0, 0)):
        """Candidate blobs of a label image (see :class:`Blobs`), centroids shifted by ``offset``."""
        blobs, _ = self._blobs(labels)
        return Blobs(blobs.xy + np.asarray(offset, dtype=float), blobs.area_px, blobs.roundness, blobs.colour)

    def _blobs(self, labels):
        """(Blobs in the label image's coordinates, pieces) where pieces = (cc, component, box) locate each
        blob's pixels: ``cc == component[i]`` and ``labels == colour[i] + 1`` inside ``box[i]`` (x0, y0, x1, y1).

        One connected-components pass over all colours, then one compiled sweep over the boxes of the
        components big enough to matter sums each (component, colour) pair's pixels and moments: a component
        holding two touching markers of different colours splits into its colours. Area and roundness checks
        (axis ratio and fill of the moment ellipse, aspect and fill of the pair's box; 1 for a disc) run on
        those sums as arrays.
        """
        p = self.profile
        n_col = len(p.colours) + 1
        n, cc, stats, _ = cv2.connectedComponentsWithStatsWithAlgorithm(labels, 8, cv2.CV_32S, cv2.CCL_BBDT)
        # BBDT: about 3x faster here than OpenCV's default (Spaghetti) on sparse 8-connected masks
        area = stats[:, cv2.CC_STAT_AREA]
        comps = np.flatnonzero((area >= p.min_area_px) & (area <= 4 * p.max_area_px))
        comps = comps[comps > 0]
        if comps.size == 0:
            return _no_blobs(), (cc, np.zeros(0, int), np.zeros((0, 4), int))
        sums, boxes = pair_stats(labels, cc, stats[comps, :4].astype(np.int64), comps.astype(np.int32), n_col)
        cnt = sums[:, :, 0]
        good = (cnt >= p.min_area_px) & (cnt <= p.max_area_px)
        good[:, 0] = False
        ki, ci = np.nonzero(good)
        s = sums[ki, ci]
        a = s[:, 0]
        mx, my = s[:, 1] / a, s[:, 2] / a
        vxx, vyy, vxy = s[:, 3] / a - mx * mx, s[:, 4] / a - my * my, s[:, 5] / a - mx * my
        half_tr = 0.5 * (vxx + vyy)
        root = np.sqrt(np.maximum(0.25 * (vxx - vyy) ** 2 + vxy ** 2, 0.0))
        l1, l2 = half_tr + root, np.maximum(half_tr - root, 1e-12)
        ellipse_fill = a / (4.0 * math.pi * np.sqrt(l1 * l2))
        box = boxes[ki, ci]
        bw, bh = (box[:, 2] - box[:, 0] + 1).astype(float), (box[:, 3] - box[:, 1] + 1).astype(float)
        box_fill = a / (0.25 * math.pi * bw * bh)
        roundness = np.minimum.reduce([np.sqrt(l2 / l1), ellipse_fill, 1.0 / ellipse_fill,
                                       np.minimum(bw, bh) / np.maximum(bw, bh), box_fill, 1.0 / box_fill])
        ok = roundness >= p.roundness_min
        blobs = Blobs(np.stack([mx[ok], my[ok]], axis=1), a[ok], roundness[ok], ci[ok] - 1)
        return blobs, (cc, comps[ki[ok]], box[ok])

    def _typical_area(self, blobs):
        """The median over colours of each colour's roundest blob's area (a marker's expected size)."""
        roundest = [blobs.area_px[blobs.colour == k][np.argmax(blobs.roundness[blobs.colour == k])]
                    for k in range(len(self._rows)) if np.any(blobs.colour == k)]
        return float(np.median(roundest)) if roundest else 1.0

    def detect(self, image, *, predicted_px=None, roi_margin_px=None):
        """Detect the markers of ``image`` (H, W, 3) uint8 BGR.

        predicted_px : optional ndarray, shape (M, 2): where each marker is expected (NaN rows for unknown).
        roi_margin_px : with predictions, search only the box around them grown by this many pixels.
        Returns a :class:`Detection`.
        """
        check_image(image)
        if image.strides[2] != 1 or image.strides[1] != 3:  # a flipped or strided view: OpenCV wants rows
            image = np.ascontiguousarray(image)
        m = len(self.marker_names)
        pred = None
        if predicted_px is not None:
            pred = np.asarray(predicted_px, dtype=float)
            if pred.shape != (m, 2):
                raise ValueError(f"predicted_px must have shape ({m}, 2), got {pred.shape}")
        if roi_margin_px is not None and not roi_margin_px > 0:
            raise ValueError(f"roi_margin_px must be positive, got {roi_margin_px}")
        x0, y0, x1, y1 = self._roi(image.shape, pred, roi_margin_px)
        mask = np.zeros(image.shape[:2], np.uint8)
        points = np.full((m, 2), np.nan)
        conf = np.zeros(m)
        area = np.full(m, np.nan)
        ambiguous = np.zeros(m, dtype=bool)
        if x1 <= x0:
            return Detection(points, conf, area, ambiguous, mask, _no_blobs(), (x0, y0, x1, y1))
        sub = image[y0:y1, x0:x1]
        labels, hsv = self._classify(sub)
        mask[y0:y1, x0:x1] = labels
        local, pieces = self._blobs(labels)
        blobs = Blobs(local.xy + (x0, y0), local.area_px, local.roundness, local.colour)
        chosen = np.full(m, -1)
        typical = None
        for k, rows in enumerate(self._rows):
            sel = np.flatnonzero(blobs.colour == k)
            if sel.size == 0:
                continue
            xy = blobs.xy[sel]
            if len(rows) == 1:
                j = rows[0]
                if pred is not None and np.isfinite(pred[j]).all():
                    diff = xy - pred[j]
                    d = np.sqrt(diff[:, 0] ** 2 + diff[:, 1] ** 2)
                    best = int(np.argmin(d))
                    if d[best] > self.gate_px:
                        continue
                    near = d.size > 1 and np.partition(d, 1)[1] - d[best] < self.margin_px
                    c = blobs.roundness[sel[best]] * (0.5 if near else 1.0)
                else:
                    if typical is None:
                        typical = self._typical_area(blobs)
                    score = blobs.roundness[sel] - np.abs(np.log(blobs.area_px[sel] / typical))
                    best = int(np.argmax(score))
                    c = blobs.roundness[sel[best]] / sel.size
                chosen[j] = sel[best]
                conf[j] = min(1.0, c)
                area[j] = blobs.area_px[sel[best]]
                continue
            p = pred[rows] if pred is not None else np.full((len(rows), 2), np.nan)
            result = assign_by_prediction(xy, p, gate_px=self.gate_px, margin_px=self.margin_px)
            ambiguous[rows] = result.ambiguous
            for j, idx in zip(rows, result.index):
                if idx >= 0:
                    chosen[j] = sel[idx]
                    conf[j] = min(1.0, blobs.roundness[sel[idx]])
                    area[j] = blobs.area_px[sel[idx]]
        for j in np.flatnonzero(chosen >= 0):
            b = chosen[j]
            x, y = self._refine(hsv, labels, pieces, b, local.colour[b])
            points[j] = (x + x0, y + y0)
        if ambiguous.any():
            logger.debug("ambiguous shared-colour markers: %s",
                         ", ".join(n for n, a in zip(self.marker_names, ambiguous) if a))
        return Detection(points, conf, area, ambiguous, mask, blobs, (x0, y0, x1, y1))
