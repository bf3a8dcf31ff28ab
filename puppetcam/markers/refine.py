"""A chosen blob's sub-pixel centre.

The blob's holes (the white specular highlight) are filled and it is grown into its shadowed rim: compression
strips the colour from the dark side of a shaded marker first (chroma is quantised in absolute steps), which
biases a plain centroid towards the light, so pixels next to the blob that are darker than 0.8 of its mean, of
roughly its hue and at least half the saturation gate are added back. Then

- a whole disc: the mean of its pixel centres (the centroid);
- a covered one (a rod, a limb or a finger over part of it): the centre of the circle through its visible rim,
  the occluder's cut edges left out (:func:`puppetcam.markers.kernels.fit_contour`). The centroid of a cut disc
  leans toward the part that shows, by up to half the radius; the rim's circle does not.
"""

from __future__ import annotations

import cv2
import numpy as np

from .kernels import fit_contour

_K5 = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))


class Refiner:
    """loose : (colours, 256) bool, hue bytes near each colour (1.5 tolerances); lower : the (h, s, v) gate."""

    def __init__(self, loose, lower):
        self.loose = loose
        self.lower = lower

    def centre(self, hsv, labels, pieces, *, whole):
        """(x, y) in ``labels``' coordinates of the blob made of ``pieces`` (see
        :meth:`puppetcam.markers.MarkerDetector._blobs`); ``whole``: the blob is an uncovered disc."""
        h, w = labels.shape
        colour = pieces[0][3]
        X0 = max(min(int(p[2][0]) for p in pieces) - 2, 0)
        Y0 = max(min(int(p[2][1]) for p in pieces) - 2, 0)
        X1 = min(max(int(p[2][2]) for p in pieces) + 3, w)
        Y1 = min(max(int(p[2][3]) for p in pieces) + 3, h)
        lab = labels[Y0:Y1, X0:X1] == colour
        blob = None
        for cc, comp, _, _, (sx, sy), alone in pieces:
            part = ((cc[Y0:Y1, X0:X1] == comp) & lab).view(np.uint8)
            if not alone:  # the component holds other pieces of this colour too: keep the one at the seed
                _, part_cc = cv2.connectedComponents(part, connectivity=4)
                part = (part_cc == part_cc[sy - Y0, sx - X0]).view(np.uint8)
            blob = part if blob is None else blob | part
        c = hsv[Y0:Y1, X0:X1]
        contours, _ = cv2.findContours(blob, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        if contours:
            cv2.drawContours(blob, contours, -1, 1, -1)  # fill the holes (the white highlight)
        near = self.loose[colour - 1][c[:, :, 0]]
        # the rim candidates: dark enough to be the shadowed side, bright and saturated enough to be colour
        lo = (0, self.lower[1] // 2, self.lower[2] // 3)
        hi = (255, 255, max(int(0.8 * cv2.mean(c[:, :, 2], blob)[0]) - 1, 0))
        rim = cv2.bitwise_and(cv2.inRange(c, lo, hi), cv2.dilate(blob, _K5))
        grown = (blob.astype(bool) | ((rim > 0) & near)).view(np.uint8)
        if not whole:
            xy = self._rim_centre(grown, X0, Y0, w, h)
            if xy is not None:
                return xy
        mom = cv2.moments(grown, binaryImage=True)
        return X0 + mom["m10"] / mom["m00"], Y0 + mom["m01"] / mom["m00"]

    @staticmethod
    def _rim_centre(grown, X0, Y0, w, h):
        contours, _ = cv2.findContours(grown, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        if not contours:
            return None
        pts = contours[0] if len(contours) == 1 else np.concatenate(contours)
        # where the frame (or the region searched) cuts the marker, the edge is not its rim: fit_contour leaves
        # those points out
        fit = fit_contour(pts.reshape(-1, 2), X0, Y0, w, h)
        if not np.isfinite(fit[0]) or fit[3] < 0.25:
            return None
        return float(fit[0]), float(fit[1])
