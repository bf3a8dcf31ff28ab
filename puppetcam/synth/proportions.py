"""Synthetic truth for measuring a puppet (issue 14): figures of random proportions with markers off the joint
centres, and cameras of unknown focal length.

Every animator's puppet differs from the bundled mannequin: bones a fifth longer or shorter, markers glued on the
surface of the limbs about a limb's radius from the joint. :func:`random_puppet` draws such a figure from a
template; :func:`unknown_focal_intrinsics` and :func:`unknown_focal_cameras` draw webcams whose field of view is
not known (50-85 degrees horizontal). All take an explicit ``rng`` and return plain values.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.camera import Intrinsics
from ..model.kinematics import Skeleton
from ..model.puppet import Puppet
from .problems import look_at
from .session import SynthCamera

LIMB_RADIUS_FRACTION = 0.03  # a limb's radius as a share of the figure's height: 9 mm on the 30 cm mannequin
HFOV_RANGE_DEG = (50.0, 85.0)  # ordinary webcams


def mirror_pairs(puppet: Puppet):
    """{joint index: index of its mirror twin} for the joints named ``l_*`` / ``r_*`` that have a twin."""
    names = puppet.joint_names
    out = {}
    for i, n in enumerate(names):
        for a, b in (("l_", "r_"), ("r_", "l_")):
            if n.startswith(a) and b + n[2:] in names:
                out[i] = names.index(b + n[2:])
    return out


def limb_direction(puppet: Puppet, i):
    """Unit direction, in joint ``i``'s own frame at rest, of the segment a marker at joint ``i`` is glued to:
    the longest bone out of the joint (the segment that turns with it), else the bone into it (a wrist's hand
    continues its forearm). Returns ndarray, shape (3,)."""
    kids = puppet.children(i)
    if kids:
        v = max((puppet.joints[k].offset_m for k in kids), key=lambda o: float(np.linalg.norm(o)))
    else:
        v = puppet.joints[i].offset_m
    n = float(np.linalg.norm(v))
    return np.asarray(v, float) / n if n > 1e-12 else np.array([0.0, 1.0, 0.0])


def _perpendicular(b, rng):
    """A random unit vector perpendicular to the unit vector ``b``, uniform in angle around it."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(b[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    e1 = np.cross(b, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(b, e1)
    phi = rng.uniform(0.0, 2.0 * math.pi)
    return math.cos(phi) * e1 + math.sin(phi) * e2


def _rest_extent(puppet: Puppet):
    origins = Skeleton(puppet).forward(np.tile(np.eye(3), (len(puppet.joints), 1, 1)))[1]
    return float(origins[:, 1].max() - origins[:, 1].min())


def random_puppet(base: Puppet, rng: np.random.Generator, *, spread=0.2, symmetric=True,
                  marker_offset_m=None, offset_spread=0.3, rigid_torso=False, name=None) -> Puppet:
    """A figure like ``base`` with random proportions and markers off the joint centres.

    Parameters
    ----------
    base : Puppet
        The template (joint tree, DOFs, limits, colours are kept).
    rng : numpy.random.Generator
    spread : float
        Each bone (every joint's ``offset_m``) is scaled by a factor drawn uniformly in [1 - spread, 1 + spread]
        (0.2: +-20 %). 0 keeps the bones.
    symmetric : bool
        The ``l_*`` and ``r_*`` twins (:func:`mirror_pairs`) get the same factor, so the figure stays
        left/right symmetric; False draws every bone on its own.
    marker_offset_m : float or None
        How far each marker sits from its joint's centre: about a limb's radius, by default
        ``LIMB_RADIUS_FRACTION`` (3 %) of ``base.height_m`` (9 mm on the 30 cm mannequin); 0 keeps every marker
        at its centre. Each marker's distance is this times a factor uniform in [1 - offset_spread,
        1 + offset_spread]; its direction is perpendicular to the limb it sits on (:func:`limb_direction`), at a
        random angle around it, in the joint's own frame (so it turns with the joint). Marker offsets are drawn
        per marker, never mirrored (markers are placed by hand).
    rigid_torso : bool
        True leaves the markers whose joint centre is fixed to the torso but whose joint turns (the mannequin's
        shoulders and hips) at their centres, so they stay rigid with the torso (the cold start's seven rigid
        markers); False (the default) moves them off-centre too, so they turn with the arm or leg.
    name : str or None
        The new puppet's name (default ``base.name + "-random"``).

    Returns
    -------
    Puppet
        ``height_m`` scaled with the figure's standing extent (lowest to highest joint at rest), ``source``
        empty. :func:`puppetcam.model.save_puppet` writes it as a version 2 file. The true scale factors are
        ``puppet.bone_offsets_m`` against ``base.bone_offsets_m``.

    Examples
    --------
    >>> import numpy as np, puppetcam
    >>> from puppetcam.synth.proportions import random_puppet
    >>> base = puppetcam.default_puppet()
    >>> p = random_puppet(base, np.random.default_rng(1))
    >>> ratio = np.linalg.norm(p.bone_offsets_m[1:], axis=1) / np.linalg.norm(base.bone_offsets_m[1:], axis=1)
    >>> bool(np.all((ratio >= 0.8) & (ratio <= 1.2)))
    True
    >>> 0.006 < float(np.median(np.linalg.norm(p.marker_offsets_m, axis=1))) < 0.012
    True
    """
    if not 0.0 <= float(spread) < 1.0:
        raise ValueError(f"spread must be in [0, 1), got {spread!r}")
    if not 0.0 <= float(offset_spread) < 1.0:
        raise ValueError(f"offset_spread must be in [0, 1), got {offset_spread!r}")
    distance = LIMB_RADIUS_FRACTION * base.height_m if marker_offset_m is None else float(marker_offset_m)
    if not 0.0 <= distance <= 0.25 * base.height_m:
        raise ValueError(f"marker_offset_m must be in [0, {0.25 * base.height_m:g}] m (a quarter of the height), "
                         f"got {marker_offset_m!r}")
    n = len(base.joints)
    factors = 1.0 + rng.uniform(-spread, spread, n)
    if symmetric:
        for i, k in mirror_pairs(base).items():
            if base.joint_names[i].startswith("r_"):
                factors[i] = factors[k]
    offsets = base.bone_offsets_m * factors[:, None]
    scaled = base.with_bone_offsets(offsets)
    rigid = base.rigid_joints()
    marker_offsets = np.zeros((len(base.marker_joints), 3))
    for m, i in enumerate(base.marker_joints):
        d = distance * rng.uniform(1.0 - offset_spread, 1.0 + offset_spread)
        u = _perpendicular(limb_direction(scaled, i), rng)
        if rigid_torso and rigid[i] and base.joints[i].dof != "fixed":
            continue  # (the draws above keep the other markers' offsets the same either way)
        marker_offsets[m] = d * u
    out = scaled.with_marker_offsets(marker_offsets)
    height = base.height_m * _rest_extent(out) / _rest_extent(base)
    return Puppet(name=name or f"{base.name}-random", height_m=height, joints=out.joints,
                  marker_radius_m=base.marker_radius_m)


def hfov_focal_px(width, hfov_deg):
    """The focal length (pixels) of a ``width``-pixel image with horizontal field of view ``hfov_deg``."""
    return (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)


def unknown_focal_intrinsics(rng: np.random.Generator, width=640, height=480, *, hfov_deg=HFOV_RANGE_DEG,
                             principal_jitter_px=0.0) -> Intrinsics:
    """A camera whose focal length is not known: horizontal field of view uniform in ``hfov_deg``
    (default 50-85 degrees), square pixels, no distortion, the principal point at the image centre moved by up
    to ``principal_jitter_px`` each way. The truth to compare a self-calibration with (the solver's uncalibrated
    guess is :func:`puppetcam.model.default_intrinsics`, 60 degrees).

    Returns
    -------
    Intrinsics
        ``calibrated`` True (it is the truth); the field of view is ``2 * atan(width / 2 / K[0, 0])``.
    """
    lo, hi = hfov_deg
    if not 1.0 <= lo <= hi < 180.0:
        raise ValueError(f"hfov_deg must be a range (lo, hi) within [1, 180) degrees, got {hfov_deg!r}")
    f = hfov_focal_px(width, rng.uniform(lo, hi))
    c = np.array([(width - 1) / 2.0, (height - 1) / 2.0]) + rng.uniform(-1, 1, 2) * principal_jitter_px
    K = np.array([[f, 0.0, c[0]], [0.0, f, c[1]], [0.0, 0.0, 1.0]])
    return Intrinsics(K, np.zeros(5), int(width), int(height))


def unknown_focal_cameras(n, rng: np.random.Generator, *, height_m=0.30, width=640, height=480,
                          hfov_deg=HFOV_RANGE_DEG, fill=(0.45, 0.7), spread_deg=80.0, elevation_deg=(5.0, 25.0),
                          target=(0.0, 0.0, 0.0)):
    """``n`` fixed cameras on an arc ``spread_deg`` wide in front of the figure (+z), each of unknown focal length
    (:func:`unknown_focal_intrinsics`) and placed so that a figure ``height_m`` tall fills a share ``fill`` (drawn
    uniformly in the range) of the image height, whatever its lens: a wide lens stands closer.

    Returns
    -------
    tuple of SynthCamera
        ids ``cam0``..; ``intrinsics`` the truth; ``world_view`` the camera's view of the world (the figure's
        root frame when it stands at the origin). The rig the self-calibration should find is in the views.
    """
    if n < 1:
        raise ValueError(f"cameras must be at least 1, got {n}")
    az = np.linspace(-spread_deg / 2, spread_deg / 2, n) if n > 1 else np.zeros(1)
    az = az + rng.uniform(-6.0, 6.0, n)
    cams = []
    for k in range(n):
        intr = unknown_focal_intrinsics(rng, width, height, hfov_deg=hfov_deg)
        d = intr.K[1, 1] * height_m / (rng.uniform(*fill) * height)
        a, e = math.radians(az[k]), math.radians(rng.uniform(*elevation_deg))
        pos = np.asarray(target, float) + d * np.array([math.cos(e) * math.sin(a), math.sin(e),
                                                        math.cos(e) * math.cos(a)])
        cams.append(SynthCamera(f"cam{k}", intr, look_at(pos, target)))
    return tuple(cams)
