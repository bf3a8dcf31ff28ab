"""A chosen blob's sub-pixel centre and mean hue.

The blob's holes (the white specular highlight) are filled and it is grown into its shadowed rim: compression
strips the colour from the dark side of a shaded marker first (chroma is quantised in absolute steps), which
biases a plain centroid towards the light, so pixels next to the blob that are darker than 0.8 of its mean, of
roughly its hue and at least half the saturation gate are added back. Then

- a whole disc: the mean of its pixel centres (the centroid);
- a covered one (a rod, a limb or a finger over part of it): the centre of the circle through its visible rim,
  the occluder's cut edges left out (:func:`puppetcam.markers.kernels.fit_points`). The centroid of a cut disc
  leans toward the part that shows, by up to half the radius; the rim's circle does not.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .kernels import fit_points

_K5 = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
_COS = np.cos((np.arange(256) + 0.5) * 2.0 * np.pi / 256.0)
_SIN = np.sin((np.arange(256) + 0.5) * 2.0 * np.pi / 256.0)


class Refiner:
    """loose : (colours, 256) bool, hue bytes near each colour (1.5 tolerances); lower : the (h, s, v) gate."""

    def __init__(self, loose, lower):
        self.loose = loose
        self.lower = lower

    def centre(self, hsv, labels, pieces, *, whole):
        """((x, y) in ``labels``' coordinates, mean hue in degrees) of the blob made of ``pieces`` (see
        :meth:`puppetcam.markers.MarkerDetector._blobs`); ``whole``: the blob is an uncovered disc."""
        h, w = labels.shape
        colour = pieces[0][3]
        X0 = max(min(int(p[2][0]) for p in pieces) - 2, 0)
        Y0 = max(min(int(p[2][1]) for p in pieces) - 2, 0)
        X1 = min(max(int(p[2][2]) for p in pieces) + 3, w)
        Y1 = min(max(int(p[2][3]) for p in pieces) + 3, h)
        lab = labels[Y0:Y1, X0:X1] == colour
        blob = np.zeros(lab.shape, np.uint8)
        for cc, comp, _, _, (sx, sy) in pieces:
            # the piece alone: its component's pixels of its colour, connected to its seed
            part = ((cc[Y0:Y1, X0:X1] == comp) & lab).view(np.uint8)
            _, part_cc = cv2.connectedComponents(part, connectivity=4)
            blob |= (part_cc == part_cc[sy - Y0, sx - X0]).view(np.uint8)
        c = hsv[Y0:Y1, X0:X1]
        hue_bytes = c[:, :, 0][blob.astype(bool)]
        hue = math.degrees(math.atan2(_SIN[hue_bytes].mean(), _COS[hue_bytes].mean())) % 360.0 \
            if hue_bytes.size else math.nan
        contours, _ = cv2.findContours(blob, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        if contours:
            filled = np.zeros_like(blob)
            cv2.drawContours(filled, contours, -1, 1, -1)
            blob = filled
        value = c[:, :, 2]
        # the rim candidates: dark enough to be the shadowed side, bright and saturated enough to be colour
        lo = (0, self.lower[1] // 2, self.lower[2] // 3)
        hi = (255, 255, max(int(0.8 * cv2.mean(value, blob)[0]) - 1, 0))
        rim = cv2.bitwise_and(cv2.inRange(c, lo, hi), cv2.dilate(blob, _K5))
        grown = (blob.astype(bool) | ((rim > 0) & self.loose[colour - 1][c[:, :, 0]])).view(np.uint8)
        if not whole:
            xy = self._rim_centre(grown, X0, Y0, w, h)
            if xy is not None:
                return xy, hue
        mom = cv2.moments(grown, binaryImage=True)
        return (X0 + mom["m10"] / mom["m00"], Y0 + mom["m01"] / mom["m00"]), hue

    @staticmethod
    def _rim_centre(grown, X0, Y0, w, h):
        contours, _ = cv2.findContours(grown, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        if not contours:
            return None
        pts = np.concatenate([cnt.reshape(-1, 2) for cnt in contours]).astype(float)
        pts += (X0, Y0)
        # where the frame (or the region searched) cuts the marker, the edge is not its rim
        inner = (pts[:, 0] > 0) & (pts[:, 1] > 0) & (pts[:, 0] < w - 1) & (pts[:, 1] < h - 1)
        pts = pts[inner]
        if len(pts) < 8:
            return None
        fit = fit_points(np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1]))
        if not np.isfinite(fit[0]) or fit[3] < 0.25:
            return None
        return float(fit[0]), float(fit[1])
