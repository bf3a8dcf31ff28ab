"""Find each coloured marker in a BGR image: one pass of whole-image OpenCV operations, then small vectors.

1. BGR -> HSV (hue over the full byte range), a 256-entry lookup table maps hue to a colour label,
   ``inRange`` gates out pixels too grey (saturation) or too dark (value): one label image for all colours.
2. A 3x3 morphological close fills small holes (noise, small specular highlights, which are white and so
   gated out).
3. One ``connectedComponentsWithStats`` over all colours, then one compiled sweep (:mod:`.kernels`) over the
   boxes of the components big enough to matter: per (component, colour) pair its moments and a circle fitted
   to its rim, the cut edges of an occluder left out (touching markers of different colours stay apart).
4. A blob is judged as a *partly covered disc*: its rim must cover enough of the circle's circumference, its
   area enough of the circle's, nothing may stick out of the circle, and its radius must be a marker's (the
   profile's range; with ``expected_radius_px``, near what the tracker expects at that depth). Pieces of one
   colour on one circle (a marker cut in two by a rod or a finger) are joined first. A blob shaped like a disc
   smeared along a line (motion blur) passes too, as a capsule as wide as a marker, centred on its middle
   (both in :mod:`.shapes`).
5. Per colour, the blobs that pass are given to its joints: the nearest to the joint's predicted position
   (within ``gate_px``) when the caller passes predictions (or, for a colour no other joint wears, its only
   clear disc in the region, with low confidence), else the best disc of the typical size; several joints
   sharing a colour are assigned by :mod:`puppetcam.markers.assign`, which reports ambiguity (all in
   :mod:`.choose`).
6. The centre (:mod:`.refine`): the area centroid of a whole disc, grown into its shadowed rim; the centre of
   the circle through the visible rim for a covered one (the centroid of a cut disc leans to the side that
   shows).

With predictions and ``roi_margin_px`` the pass runs only over the box around the predicted points.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace

import cv2
import numpy as np
from numpy.typing import ArrayLike

from .choose import MarkerChooser
from .image import check_image
from .kernels import piece_stats
from .profile import ColourProfile, hue_distance
from .refine import Pieces, Refiner
from .shapes import STREAK_QUALITY, join_pieces, streaks

logger = logging.getLogger(__name__)

OUTSIDE_MAX = 0.1  # share of rim points allowed outside the fitted circle: a disc has none
FILL_MAX = 1.25  # area over the circle's: a blob much larger than its rim circle is not a disc


@dataclass(frozen=True)
class Blobs:
    """Candidate blobs that passed the checks. xy : (K, 2) centres in image pixels (area centroids);
    area_px : (K,); radius_px : (K,) radius of the circle through the rim; coverage : (K,) share of that
    circle's rim that shows; fill : (K,) area over the circle's; colour : (K,) int, index into the profile's
    colours; hue_deg : (K,) mean hue of its pixels; streak : (K,) bool, a marker smeared by motion (its radius
    then that of the disc of its area). ``roundness`` (K,) is min(coverage, fill): 1 for a whole disc."""

    xy: np.ndarray
    area_px: np.ndarray
    radius_px: np.ndarray
    coverage: np.ndarray
    fill: np.ndarray
    colour: np.ndarray
    hue_deg: np.ndarray = None
    streak: np.ndarray = None

    @property
    def roundness(self):
        return np.minimum(self.coverage, np.minimum(self.fill, 1.0))


def _no_blobs():
    z = np.zeros(0)
    return Blobs(np.zeros((0, 2)), z, z, z, z, np.zeros(0, int), z, np.zeros(0, dtype=bool))


@dataclass(frozen=True)
class Detection:
    """Detected markers, rows in the detector's ``marker_names`` order.

    points_px : ndarray, shape (M, 2), NaN where not found; confidence : (M,), 0..1 (0 where not found);
    area_px, radius_px, coverage : (M,) of the chosen blob (NaN where not found); hue_deg : (M,) the chosen
    blob's mean hue (NaN where not found); ambiguous : (M,) bool, shared-colour joints left out because the
    assignment was not decidable; label_mask : (H, W) uint8, 0 for no colour else colour index + 1 (the cleaned
    label image, zero outside the region of interest); blobs : every candidate that passed the checks;
    roi : (x0, y0, x1, y1) of the region searched.
    """

    points_px: np.ndarray
    confidence: np.ndarray
    area_px: np.ndarray
    ambiguous: np.ndarray
    label_mask: np.ndarray
    blobs: Blobs
    roi: tuple
    radius_px: np.ndarray = None
    coverage: np.ndarray = None
    hue_deg: np.ndarray = None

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
        if close_px < 0 or not gate_px > 0:
            raise ValueError(f"close_px must be >= 0 and gate_px > 0, got {close_px}, {gate_px}")
        self.profile = profile
        self.marker_names = tuple(marker_names)
        self.gate_px = float(gate_px)
        self.margin_px = float(margin_px)
        self._kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (close_px, close_px)) if close_px > 1 else None
        hue = (np.arange(256) + 0.5) * 360.0 / 256.0
        d = hue_distance(hue[:, None], np.array([c.hue_deg for c in profile.colours])[None, :])  # (256, K)
        tol = np.array([c.hue_tolerance_deg for c in profile.colours])
        near = np.where(d <= tol[None, :], d, np.inf)
        nearest = np.argmin(near, axis=1)  # a pixel's hue goes to the nearest colour within its tolerance
        self._lut = np.where(np.isfinite(near[np.arange(256), nearest]), nearest + 1, 0).astype(np.uint8)
        self._lower = (0, int(round(profile.saturation_min * 255)), int(round(profile.value_min * 255)))
        loose = (d <= 1.5 * tol[None, :]).T
        self._refiner = Refiner(loose, self._lower)
        self._chooser = MarkerChooser(profile, self.marker_names, gate_px=self.gate_px, margin_px=self.margin_px)
        self.colour_index = np.array([profile.colour_of(n) for n in self.marker_names])  # (M,) each joint's colour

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

    def blobs(self, labels, offset=(0, 0), hue=None):
        """Candidate blobs of a label image (see :class:`Blobs`), centres shifted by ``offset``; ``hue`` (H, W)
        uint8 the hue channel, for the blobs' hues."""
        hue = np.zeros_like(labels) if hue is None else hue
        blobs, _ = self._blobs(labels, hue, labels.shape)
        return replace(blobs, xy=blobs.xy + np.asarray(offset, dtype=float))

    def _blobs(self, labels, hue, image_shape):
        """(Blobs in the label image's coordinates, :class:`Pieces` whose members[i] are the pieces whose
        pixels make blob i: one, or several pieces of one marker on one circle)."""
        p = self.profile
        r_min, r_max = p.radius_range_px(image_shape)
        n, cc, stats, _ = cv2.connectedComponentsWithStatsWithAlgorithm(labels, 8, cv2.CV_32S, cv2.CCL_BBDT)
        # BBDT: about 3x faster here than OpenCV's default (Spaghetti) on sparse 8-connected masks
        area = stats[:, cv2.CC_STAT_AREA]
        a_min = max(5.0, 0.5 * p.fill_min * math.pi * r_min ** 2)
        a_max = FILL_MAX * math.pi * (r_max + 1.0) ** 2
        comps = np.flatnonzero((area >= a_min) & (area <= 4 * a_max))
        comps = comps[comps > 0]
        if comps.size == 0:
            return _no_blobs(), Pieces(cc, np.zeros((0, 9), np.int64), ())
        info, sums, boxes, circ = piece_stats(labels, cc, hue, stats[comps, :4].astype(np.int64),
                                              comps.astype(np.int32), a_min)
        a = sums[:, 0]
        mx, my = sums[:, 1] / np.maximum(a, 1), sums[:, 2] / np.maximum(a, 1)
        r = circ[:, 2] + 0.5  # the circle runs through the rim pixels' centres, half a pixel inside the edge
        fill = a / (math.pi * r ** 2)
        piece = (a <= a_max) & np.isfinite(r) & (circ[:, 4] <= OUTSIDE_MAX) & (fill <= FILL_MAX) & (r <= r_max * 1.1)
        idx = np.flatnonzero(piece)
        members = [[int(i)] for i in idx]
        xy = np.stack([mx[idx], my[idx]], axis=1)
        centre = circ[idx, :2]
        radius, cover, areas, colour = r[idx], circ[idx, 3], a[idx], info[idx, 1] - 1
        hue_xy = sums[idx, 7:9].copy()
        members, xy, centre, radius, cover, areas, colour, hue_xy = join_pieces(members, xy, centre, radius, cover,
                                                                                 areas, colour, hue_xy)
        hue_deg = np.degrees(np.arctan2(hue_xy[:, 1], hue_xy[:, 0])) % 360.0 if len(hue_xy) else np.zeros(0)
        fill = areas / (math.pi * radius ** 2)
        ok = (cover >= p.rim_coverage_min) & (fill >= p.fill_min) & (radius >= r_min) & (radius <= r_max)
        keep = np.flatnonzero(ok)
        taken = {i for k in keep for i in members[k]}
        streak = [i for i in streaks(sums, r_min, r_max) if i not in taken]
        # a marker smeared by motion: a capsule as wide as a marker, its centre the middle of the exposure
        # its size for the size checks: the disc of its area (the smear's edges lose their colour to the background)
        s_r = np.sqrt(a[streak] / np.pi) if streak else np.zeros(0)
        blobs = Blobs(np.concatenate([xy[keep], np.stack([mx[streak], my[streak]], axis=1).reshape(-1, 2)]),
                      np.concatenate([areas[keep], a[streak]]), np.concatenate([radius[keep], s_r]),
                      np.concatenate([np.minimum(cover[keep], 1.0), np.full(len(streak), STREAK_QUALITY)]),
                      np.concatenate([fill[keep], np.ones(len(streak))]),
                      np.concatenate([colour[keep], info[streak, 1] - 1]).astype(int),
                      np.concatenate([hue_deg[keep], np.degrees(np.arctan2(sums[streak, 8], sums[streak, 7])) % 360.0]),
                      np.r_[np.zeros(len(keep), dtype=bool), np.ones(len(streak), dtype=bool)])
        rows = np.concatenate([comps[info[:, 0]][:, None].astype(np.int64), info[:, 1:5], boxes], axis=1)
        return blobs, Pieces(cc, rows, tuple([members[k] for k in keep] + [[i] for i in streak]))

    def detect(self, image: np.ndarray, *, predicted_px: ArrayLike | None = None,
               roi_margin_px: float | None = None, expected_radius_px: ArrayLike | None = None,
               search_box: tuple[int, int, int, int] | None = None) -> Detection:
        """Detect the markers of one image.

        Parameters
        ----------
        image : ndarray, shape (H, W, 3), uint8
            A BGR image (as OpenCV reads it).
        predicted_px : array_like, shape (M, 2), optional
            Where each marker is expected (NaN rows for unknown).
        roi_margin_px : float, optional
            With predictions, search only the box around them grown by this many pixels.
        expected_radius_px : array_like, shape (M,), optional
            Each marker's expected radius in pixels (NaN for unknown); a blob far from it (under 0.7 or over
            1.45 times) is not that marker.
        search_box : (x0, y0, x1, y1), optional
            Pixels: search this box (clipped to the image) instead of the one around the predictions.

        Returns
        -------
        Detection
            ``points_px`` (M, 2) in ``marker_names`` order, NaN where a marker was not found, and each
            marker's confidence, area and radius.

        Examples
        --------
        >>> import cv2
        >>> import puppetcam
        >>> from puppetcam.markers import default_profile
        >>> puppet = puppetcam.default_puppet()
        >>> detector = puppetcam.MarkerDetector(default_profile(puppet), puppet.marker_names)
        >>> video = cv2.VideoCapture(str(puppetcam.data.sample_session("keyframes") / "cam0.avi"))
        >>> ok, image = video.read()
        >>> detection = detector.detect(image)
        >>> detection.points_px.shape, int((detection.confidence > 0).sum())
        ((15, 2), 15)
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
        expected = None
        if expected_radius_px is not None:
            expected = np.asarray(expected_radius_px, dtype=float)
            if expected.shape != (m,):
                raise ValueError(f"expected_radius_px must have shape ({m},), got {expected.shape}")
        if roi_margin_px is not None and not roi_margin_px > 0:
            raise ValueError(f"roi_margin_px must be positive, got {roi_margin_px}")
        if search_box is not None:
            h, w = image.shape[:2]
            bx0, by0, bx1, by1 = (int(v) for v in search_box)
            x0, y0, x1, y1 = max(bx0, 0), max(by0, 0), min(bx1, w), min(by1, h)
            x0, y0 = min(x0, x1), min(y0, y1)
        else:
            x0, y0, x1, y1 = self._roi(image.shape, pred, roi_margin_px)
        mask = np.zeros(image.shape[:2], np.uint8)
        points = np.full((m, 2), np.nan)
        conf = np.zeros(m)
        area, radius, coverage, hue = (np.full(m, np.nan) for _ in range(4))
        ambiguous = np.zeros(m, dtype=bool)
        if x1 <= x0:
            return Detection(points, conf, area, ambiguous, mask, _no_blobs(), (x0, y0, x1, y1), radius, coverage,
                             hue)
        sub = image[y0:y1, x0:x1]
        labels, hsv = self._classify(sub)
        mask[y0:y1, x0:x1] = labels
        local, pieces = self._blobs(labels, cv2.extractChannel(hsv, 0), image.shape)
        blobs = replace(local, xy=local.xy + (x0, y0))
        chosen = self._chooser.choose(blobs, pred, expected, conf, ambiguous)
        found = np.flatnonzero(chosen >= 0)
        if found.size:
            b = chosen[found]
            whole = blobs.streak[b] | ((blobs.coverage[b] >= 0.9) & (blobs.fill[b] >= 0.85))  # else: the rim's centre
            r = np.full(found.size, np.nan) if expected is None else expected[found]
            points[found] = self._refiner.centres(hsv, labels, pieces, b, whole, r) + (x0, y0)
            area[found], radius[found], coverage[found] = blobs.area_px[b], blobs.radius_px[b], blobs.coverage[b]
            hue[found] = blobs.hue_deg[b]
        if ambiguous.any():
            logger.debug("ambiguous shared-colour markers: %s",
                         ", ".join(n for n, a in zip(self.marker_names, ambiguous) if a))
        return Detection(points, conf, area, ambiguous, mask, blobs, (x0, y0, x1, y1), radius, coverage, hue)
