"""Marker colour profiles: which hue marks which joint(s), how far a pixel may stray, and what a blob may look like.

A profile is a versioned JSON file (``"format": "puppetcam.colours"``, ``"version": 2``)::

    {"format": "puppetcam.colours", "version": 2,
     "saturation_min": 0.55, "value_min": 0.2,            # pixel gates, 0..1 (HSV)
     "marker_radius_px": [2.0, null],                     # a marker's radius in the image (null: a quarter of
                                                          # the image's shorter side); learned by `colours learn`
     "rim_coverage_min": 0.4, "fill_min": 0.25,           # what a partly covered disc looks like (see below)
     "colours": [{"name": "pelvis", "hue_deg": 18.0, "hue_tolerance_deg": 12.0, "joints": ["pelvis"]}, ...]}

The blob gates describe a *partly covered disc*, not one renderer's blobs: a circle is fitted to the blob's
rim (the cut edges an occluder leaves lie inside it and are left out), and the blob passes when its rim covers
at least ``rim_coverage_min`` of that circle's circumference and its area at least ``fill_min`` of the circle's
(a marker half hidden by a rod covers about 0.5 of both), nothing sticks out of the circle, and the radius lies
in ``marker_radius_px``. Version 1 files (``area_px`` and ``roundness_min``, a gate fitted to puppetcam's own
renderer) still load: their minimum area becomes the minimum radius, the rest takes the defaults.

A colour lists one joint, or several when markers share it (left and right limbs, say): the detector then tells
them apart from predicted positions (:mod:`puppetcam.markers.assign`). The default colours are the puppet
definition's ``colour_hex`` (one source of truth; see docs/markers.md); a profile file holds colours *learned*
from a camera's frame (:func:`learn_profile`), since every webcam shifts hues a little.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from ..fields import FieldReader
from ..fileio import atomic_write_json, read_json
from .image import check_image

logger = logging.getLogger(__name__)

FORMAT = "puppetcam.colours"
VERSION = 2
READS = (1, 2)
MAX_PROFILE_BYTES = 2**20
DEFAULT_TOLERANCE_DEG = 12.0


@dataclass(frozen=True)
class MarkerColour:
    """One marker colour: its hue (degrees, 0..360), how far a pixel's hue may be from it, and its joints."""

    name: str
    hue_deg: float
    hue_tolerance_deg: float
    joints: tuple

    @property
    def shared(self):
        return len(self.joints) > 1


@dataclass(frozen=True)
class ColourProfile:
    """Marker colours plus the pixel gates (saturation and value, 0..1) and the blob gates of a partly covered
    disc (see the module docstring): a marker's radius in pixels (``max_radius_px`` None: a quarter of the
    image's shorter side), the share of its rim that must show and the share of its area."""

    colours: tuple
    saturation_min: float = 0.55
    value_min: float = 0.2
    min_radius_px: float = 2.0
    max_radius_px: float | None = None
    rim_coverage_min: float = 0.4
    fill_min: float = 0.25

    def __post_init__(self):
        if not self.colours:
            raise ValueError("a colour profile needs at least one colour")
        seen = {}
        for c in self.colours:
            if not c.joints:
                raise ValueError(f"colour {c.name!r} marks no joint")
            if not 0.0 < c.hue_tolerance_deg <= 90.0:
                raise ValueError(f"colour {c.name!r}: hue_tolerance_deg must be in (0, 90], got {c.hue_tolerance_deg}")
            for j in c.joints:
                if j in seen:
                    raise ValueError(f"joint {j!r} is in colours {seen[j]!r} and {c.name!r}")
                seen[j] = c.name
        for name in ("saturation_min", "value_min", "fill_min"):
            v = getattr(self, name)
            if not 0.0 <= v < 1.0:
                raise ValueError(f"{name} must be in [0, 1), got {v}")
        if not 0.0 < self.rim_coverage_min < 1.0:
            raise ValueError(f"rim_coverage_min must be in (0, 1), got {self.rim_coverage_min}")
        if not (math.isfinite(self.min_radius_px) and 0.5 <= self.min_radius_px <= 1000.0):
            raise ValueError(f"marker_radius_px: the minimum must be in [0.5, 1000] px, got {self.min_radius_px}")
        if self.max_radius_px is not None and not (math.isfinite(self.max_radius_px)
                                                   and self.min_radius_px < self.max_radius_px <= 10000.0):
            raise ValueError(f"marker_radius_px: the maximum must exceed the minimum ({self.min_radius_px}) and be "
                             f"at most 10000 px, got {self.max_radius_px}")

    @property
    def joints(self):
        """Every joint the profile marks, colour by colour."""
        return tuple(j for c in self.colours for j in c.joints)

    def colour_of(self, joint):
        """Index into ``colours`` of the colour marking ``joint``."""
        for k, c in enumerate(self.colours):
            if joint in c.joints:
                return k
        raise ValueError(f"the colour profile has no colour for joint {joint!r}")

    def check_joints(self, marker_names):
        """ValueError unless the profile colours exactly the puppet's markers ``marker_names``."""
        names = tuple(marker_names)
        extra = [j for j in self.joints if j not in names]
        if extra:
            raise ValueError(f"colour profile names joints the puppet lacks: {', '.join(extra)} "
                             f"(the puppet's markers are {', '.join(names)})")
        missing = [j for j in names if j not in self.joints]
        if missing:
            raise ValueError(f"colour profile has no colour for markers {', '.join(missing)}")

    def radius_range_px(self, image_shape):
        """(min, max) marker radius in pixels for an image of ``image_shape`` (H, W, ...)."""
        top = self.max_radius_px if self.max_radius_px is not None else 0.25 * min(image_shape[:2])
        return self.min_radius_px, max(top, self.min_radius_px + 1.0)

    def with_hues(self, hues_deg):
        """A copy with each colour's hue replaced (``hues_deg``: one per colour)."""
        return replace(self, colours=tuple(replace(c, hue_deg=float(h) % 360.0)
                                           for c, h in zip(self.colours, hues_deg, strict=True)))


def hue_of_hex(hex_colour):
    """Hue in degrees of an sRGB ``#rrggbb`` colour."""
    r, g, b = (int(hex_colour[i:i + 2], 16) for i in (1, 3, 5))
    hsv = cv2.cvtColor(np.array([[[b, g, r]]], np.uint8), cv2.COLOR_BGR2HSV_FULL)[0, 0]
    return float(hsv[0]) * 360.0 / 256.0


def hue_distance(a, b):
    """Absolute angular distance of hues in degrees (broadcasts)."""
    d = np.abs(np.asarray(a, float) - np.asarray(b, float)) % 360.0
    return np.minimum(d, 360.0 - d)


def _tolerances(hues, max_tol):
    """Per hue: ``max_tol`` or half the gap to the nearest other hue, whichever is smaller (the lookup table
    gives a pixel to the nearest colour, so windows may touch)."""
    hues = np.asarray(hues, float)
    out = np.full(len(hues), float(max_tol))
    for k in range(len(hues)):
        others = np.delete(hues, k)
        if len(others):
            out[k] = min(out[k], 0.5 * float(hue_distance(hues[k], others).min()))
    return out


def profile_from_colours(joint_colours, *, tolerance_deg=DEFAULT_TOLERANCE_DEG, **gates):
    """A profile from ``{joint: "#rrggbb"}``; joints with the same hex share a colour."""
    groups = {}
    for joint, hex_colour in joint_colours.items():
        groups.setdefault(hex_colour.lower(), []).append(joint)
    hues = [hue_of_hex(h) for h in groups]
    tols = _tolerances(hues, tolerance_deg)
    colours = tuple(MarkerColour(name=joints[0] if len(joints) == 1 else "+".join(joints), hue_deg=h,
                                 hue_tolerance_deg=float(t), joints=tuple(joints))
                    for (hx, joints), h, t in zip(groups.items(), hues, tols))
    return ColourProfile(colours, **gates)


def default_profile(puppet, **gates):
    """The profile of a puppet definition's ``colour_hex`` markers (the bundled mannequin's defaults)."""
    return profile_from_colours({puppet.joints[i].name: puppet.joints[i].colour_hex for i in puppet.marker_joints},
                                **gates)


def profile_document(profile):
    """The profile as a JSON-ready dict (the file format above)."""
    return {
        "format": FORMAT, "version": VERSION,
        "saturation_min": profile.saturation_min, "value_min": profile.value_min,
        "marker_radius_px": [profile.min_radius_px, profile.max_radius_px],
        "rim_coverage_min": profile.rim_coverage_min, "fill_min": profile.fill_min,
        "colours": [{"name": c.name, "hue_deg": round(c.hue_deg, 3), "hue_tolerance_deg": round(c.hue_tolerance_deg, 3),
                     "joints": list(c.joints)} for c in profile.colours],
    }


def save_profile(path, profile):
    atomic_write_json(path, profile_document(profile))


def profile_from_document(doc, *, path="<dict>"):
    """The :class:`ColourProfile` of a parsed profile document (version 1 or 2); FileFormatError names the
    file (``path``) and the field."""
    r = FieldReader(path)
    version = r.header(doc, FORMAT, READS, what="colour profile")
    gates = _gates_v1(r, doc) if version == 1 else _gates_v2(r, doc)
    colours = []
    for k, c in enumerate(r.list(doc, "colours", min_len=1, max_len=256)):
        where = f"colours[{k}]"
        r.object(c, None, where)
        joints = r.list(c, "joints", where, min_len=1, max_len=64)
        names = tuple(r.string(joints, i, f"{where}.joints", nonempty=True, max_len=100) for i in range(len(joints)))
        name = r.string(c, "name", where, default="+".join(names), max_len=200)
        colours.append(MarkerColour(name, r.number(c, "hue_deg", where, lo=0.0, hi=360.0) % 360.0,
                                    r.number(c, "hue_tolerance_deg", where, lo=0.0, hi=90.0), names))
    with r.checking("colours"):
        return ColourProfile(tuple(colours), saturation_min=r.number(doc, "saturation_min", lo=0.0, hi=1.0),
                             value_min=r.number(doc, "value_min", lo=0.0, hi=1.0), **gates)


def _gates_v1(r, doc):
    """Version 1's ``area_px`` [min, max] and ``roundness_min``: the smallest area gives the smallest radius; the
    largest area and the roundness gate were fitted to puppetcam's renderer, so they give way to the defaults."""
    area = r.array(doc, "area_px", shape=(2,), lo=1e-9)
    if not area[0] < area[1]:
        raise r.fail("area_px", f"must be [min, max] with min < max, got {area.tolist()}")
    r.number(doc, "roundness_min", lo=0.0, hi=1.0)
    return {"min_radius_px": float(min(max(math.sqrt(area[0] / math.pi), 0.5), 1000.0))}


def _gates_v2(r, doc):
    radius = r.list(doc, "marker_radius_px", min_len=2, max_len=2)
    return {"min_radius_px": r.number(radius, 0, "marker_radius_px", lo=0.5, hi=1000.0),
            "max_radius_px": r.number(radius, 1, "marker_radius_px", lo=0.5, hi=10000.0, default=None),
            "rim_coverage_min": r.number(doc, "rim_coverage_min", lo=0.0, hi=1.0),
            "fill_min": r.number(doc, "fill_min", lo=0.0, hi=1.0)}


def load_profile(path: str | os.PathLike) -> ColourProfile:
    """Read a marker colour profile (``puppetcam colours learn`` writes them; :func:`save_profile` too).

    Parameters
    ----------
    path : str or os.PathLike
        The profile's JSON file.

    Returns
    -------
    ColourProfile
        The hue of each marker colour and the detector's gates; ``puppetcam.replay(..., profile=...)`` and
        :class:`~puppetcam.markers.MarkerDetector` take it.

    Raises
    ------
    puppetcam.FileFormatError
        The file is malformed; the message names the file and the field.

    Examples
    --------
    >>> import puppetcam
    >>> from puppetcam.markers import default_profile, save_profile
    >>> save_profile("mannequin.colours.json", default_profile(puppetcam.default_puppet()))
    >>> profile = puppetcam.load_profile("mannequin.colours.json")
    >>> len(profile.colours), profile.colours[0].hue_deg
    (15, 18.281)
    """
    path = Path(path)
    return profile_from_document(read_json(path, what="colour profile", max_bytes=MAX_PROFILE_BYTES), path=path)


def _circular_median_deg(h):
    """A robust centre of hues (degrees): the circular mean, then the median of offsets from it."""
    a = np.radians(h)
    mean = math.degrees(math.atan2(np.sin(a).mean(), np.cos(a).mean()))
    off = (h - mean + 180.0) % 360.0 - 180.0
    return (mean + float(np.median(off))) % 360.0, float(np.percentile(np.abs(off - np.median(off)), 95))


def learn_profile(image, positions, *, base, radius_px=5.0, tolerance_deg=DEFAULT_TOLERANCE_DEG, learn_size=True):
    """Sample each marker's hue around a clicked pixel and return ``base`` with the learned hues.

    image : ndarray, shape (H, W, 3), uint8 BGR.
    positions : dict joint name -> (x, y) pixel, approximately the marker's centre. A colour shared by several
        joints takes the hues of all its clicked joints; colours with no click keep their hue.
    base : the profile to update (its joints, grouping and gates), e.g. :func:`default_profile`.
    Tolerances become the smaller of ``tolerance_deg`` and half the gap to the nearest other colour, and
    never less than the spread of the sampled hues. With ``learn_size`` the markers' radius range is learned too
    (see :func:`_learn_size`): this camera's markers, not a renderer's. ValueError names a joint whose sample holds no
    saturated pixel, or a position outside the image.
    """

    check_image(image)
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV_FULL)
    h_img, w_img = image.shape[:2]
    yy, xx = np.mgrid[-int(radius_px):int(radius_px) + 1, -int(radius_px):int(radius_px) + 1]
    disc = xx ** 2 + yy ** 2 <= radius_px ** 2
    samples = {k: [] for k in range(len(base.colours))}
    for joint, xy in positions.items():
        k = base.colour_of(joint)
        try:
            x, y = (float(v) for v in xy)
        except (TypeError, ValueError):
            raise ValueError(f"position of {joint!r} must be [x, y], got {xy!r:.60}") from None
        if not (0 <= x < w_img and 0 <= y < h_img):
            raise ValueError(f"position of {joint!r} ({x:.1f}, {y:.1f}) is outside the {w_img}x{h_img} image")
        px = np.clip(np.round(x + xx[disc]).astype(int), 0, w_img - 1)
        py = np.clip(np.round(y + yy[disc]).astype(int), 0, h_img - 1)
        pix = hsv[py, px].astype(float)
        good = (pix[:, 1] >= base.saturation_min * 255) & (pix[:, 2] >= base.value_min * 255)
        if good.sum() < 3:
            raise ValueError(f"no saturated marker pixels within {radius_px} px of {joint!r} at ({x:.0f}, {y:.0f})")
        samples[k].append(pix[good, 0] * 360.0 / 256.0)
    hues, spreads = [], []
    for k, c in enumerate(base.colours):
        if samples[k]:
            h, spread = _circular_median_deg(np.concatenate(samples[k]))
        else:
            h, spread = c.hue_deg, 0.0
        hues.append(h)
        spreads.append(spread)
    tols = np.maximum(_tolerances(hues, tolerance_deg), np.minimum(spreads, tolerance_deg))
    logger.info("learned %d marker hues from %d clicks", sum(bool(s) for s in samples.values()), len(positions))
    learned = replace(base, colours=tuple(replace(c, hue_deg=float(h), hue_tolerance_deg=float(t))
                                          for c, h, t in zip(base.colours, hues, tols)))
    return _learn_size(learned, image, positions) if learn_size else learned


def _learn_size(profile, image, positions):
    """The profile with its largest marker radius set from the clicked markers' radii in this camera: four times
    their median (the puppet may come nearer than when learned), or as it was when fewer than three clicked
    markers are found as discs."""
    from .detector import MarkerDetector

    names = profile.joints
    pred = np.full((len(names), 2), np.nan)
    for joint, xy in positions.items():
        pred[names.index(joint)] = xy
    det = MarkerDetector(profile, names).detect(image, predicted_px=pred)
    r = det.radius_px[np.isfinite(det.radius_px) & (det.coverage >= 0.8)]
    if r.size < 3:
        return profile
    hi = float(np.clip(4.0 * np.median(r), profile.min_radius_px + 1.0, 10000.0))
    return replace(profile, max_radius_px=hi)


def load_positions(path):
    """Clicked marker positions: a JSON object joint -> [x, y] (or {"points": {...}})."""
    path = Path(path)
    doc = read_json(path, what="positions file", max_bytes=MAX_PROFILE_BYTES)
    r = FieldReader(path)
    if isinstance(doc, dict) and isinstance(doc.get("points"), dict):
        doc = doc["points"]
    if not r.object(doc, None, "positions"):
        raise r.fail("positions", "must map joint names to [x, y], got an empty object")
    return {k: tuple(r.array(doc, k, shape=(2,), lo=-1e6, hi=1e6)) for k in doc}
