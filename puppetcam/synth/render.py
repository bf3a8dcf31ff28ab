"""Render the puppet: wooden bones and shaded spherical markers, an optional animator's hand, with ground truth.

The figure is drawn as a mannequin: a thin axle between each joint and its parent, a thicker wooden segment
over the middle of it (kept clear of the markers), a head, and a coloured sphere at every marker joint
(colour from the puppet definition's ``colour_hex``; centre and radius from its ``marker_offset_m`` and
``marker_radius_m``, unless the :class:`Look` gives one radius for all). A :class:`Look` with ``rod_radius_m`` draws another
kind of puppet instead: rods from joint centre to joint centre, through the markers, thick enough on the
torso to cover parts of the pelvis, chest, shoulder and hip markers from many views. Occlusion is exact per pixel (:mod:`.raster`). The
ground truth lists every marker's centre in the camera frame, its projection, its radius in pixels and the
fraction of it that is visible (occlusion by the figure itself and by the hand, and the image border).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model.camera import Intrinsics
from ..model.kinematics import Pose, Skeleton
from ..model.puppet import Puppet
from ..model.views import View
from .raster import Light, Material, Raster, hex_rgb

MARKER_ID0 = 0  # marker m has id m; everything else is negative
BODY_ID = -2
HAND_ID = -3


@dataclass(frozen=True)
class Look:
    """Sizes (metres) and materials of the drawn figure. ``marker_radius_m`` None draws each marker with the
    puppet's own ``marker_radius_m`` (8 mm for a version 1 puppet file); a number draws every marker that size."""

    marker_radius_m: float | None = None
    axle_radius_m: float = 0.0025
    segment_radius_m: float = 0.0055
    torso_radius_m: float = 0.012
    head_radius_m: float = 0.014
    wood_hex: str = "#d2b48c"
    skin_hex: str = "#e0ac8c"
    marker_specular: float = 0.35
    marker_shininess: float = 60.0
    wood_specular: float = 0.12
    rod_radius_m: float | None = None  # rods through the markers instead of inset segments (None: the mannequin)
    torso_rod_radius_m: float | None = None  # the torso's rods (default: rod_radius_m)


def rod_look(marker_radius_m=0.008, *, rod_fraction=0.5, torso_fraction=0.75):
    """A rod puppet: limb rods ``rod_fraction`` and torso rods ``torso_fraction`` of the marker radius thick,
    drawn from joint centre to joint centre, so they cross the markers they join."""
    return Look(marker_radius_m=marker_radius_m, rod_radius_m=rod_fraction * marker_radius_m,
                torso_rod_radius_m=torso_fraction * marker_radius_m, head_radius_m=1.6 * marker_radius_m)


@dataclass(frozen=True)
class Hand:
    """An animator's hand: palm centre (3,) and orientation (3, 3) in the puppet's root frame, metres.
    The fingers point along the orientation's first column."""

    centre_root: np.ndarray
    R_root: np.ndarray = field(default_factory=lambda: np.eye(3))
    scale: float = 1.0


@dataclass(frozen=True)
class FrameTruth:
    """Ground truth of one rendered image, rows in ``puppet.marker_names`` order.

    markers_cam : (M, 3) centres in the camera frame, metres; projections_px : (M, 2) exact projections
    (NaN outside the image or behind the camera, as :func:`puppetcam.synth.problems.project_points`);
    radius_px : (M,) apparent radius; visible_fraction : (M,) share of the sphere's in-image pixels not hidden;
    visible : (M,) bool, at least half visible and the projection inside the image (and, for a frame rendered with
    motion blur, smeared over at most its own diameter during the exposure: a longer smear leaves too little of
    the marker's colour in any pixel to be seen as a marker); smear_px : (M,) how far each projection moved
    during the exposure (None without motion blur).
    """

    markers_cam: np.ndarray
    projections_px: np.ndarray
    radius_px: np.ndarray
    visible_fraction: np.ndarray
    visible: np.ndarray
    smear_px: np.ndarray | None = None


def _unit(v):
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def marker_radii(puppet: Puppet, look: Look):
    """The drawn radius of each marker, metres: ndarray, shape (M,) (the look's one size, else the puppet's)."""
    if look.marker_radius_m is not None:
        return np.full(len(puppet.marker_joints), float(look.marker_radius_m))
    return puppet.marker_radii_m


def figure_primitives(puppet: Puppet, pose: Pose, look: Look):
    """Spheres and capsules of the figure in its root frame.

    Returns (spheres, capsules): spheres a list of (centre (3,), radius, rgb, id); capsules a list of
    (a (3,), b (3,), radius, rgb, id). Marker spheres have ids 0..M-1 in marker order.
    """
    skel = Skeleton(puppet)
    R_world, origin = skel.forward(pose.R_local)
    centres = skel.markers_from_frames(R_world, origin)
    radii = marker_radii(puppet, look)
    wood = hex_rgb(look.wood_hex)
    spheres, capsules = [], []
    for m, i in enumerate(puppet.marker_joints):
        spheres.append((centres[m], radii[m], hex_rgb(puppet.joints[i].colour_hex), MARKER_ID0 + m))
    # the wood keeps clear of the biggest marker (markers at the joint centres would otherwise sink into it)
    big = float(radii.max()) if len(radii) else 0.0
    clear = big + 0.002
    rigid = puppet.rigid_joints()
    for i, j in enumerate(puppet.joints):
        if j.parent < 0:
            continue
        a, b = origin[j.parent], origin[i]
        length = float(np.linalg.norm(b - a))
        if length < 1e-9:
            continue
        if look.rod_radius_m is not None:
            torso = rigid[i] and rigid[j.parent]  # both ends fixed to the root: a torso rod
            capsules.append((a, b, (look.torso_rod_radius_m or look.rod_radius_m) if torso else look.rod_radius_m,
                             wood, BODY_ID))
            if torso and not puppet.children(i) and j.marker and len(puppet.children(j.parent)) >= 3:
                d = (b - a) / length  # the neck: a head on top of its marker
                spheres.append((b + d * (big + look.head_radius_m), look.head_radius_m, wood,
                                BODY_ID))
            continue
        capsules.append((a, b, look.axle_radius_m, wood, BODY_ID))
        d = (b - a) / length
        is_spine = j.parent == 0 and puppet.children(i) and len(puppet.children(i)) >= 2
        r = look.torso_radius_m if is_spine else look.segment_radius_m
        inset = clear + r
        if length > 2 * inset:
            capsules.append((a + inset * d, b - inset * d, r, wood, BODY_ID))
        if not puppet.children(i) and j.marker and i != 0 and puppet.joints[j.parent].parent == 0 \
                and len(puppet.children(j.parent)) >= 3:
            # a leaf hanging off the chest (the neck): put the head on top of it
            spheres.append((b + d * (clear + look.head_radius_m + 0.002), look.head_radius_m, wood, BODY_ID))
    return spheres, capsules


def hand_primitives(hand: Hand, look: Look):
    """Capsules of a hand (palm, four fingers, thumb) in the root frame: list of (a, b, radius, rgb, id)."""
    s = float(hand.scale)
    R = np.asarray(hand.R_root, float)
    c = np.asarray(hand.centre_root, float)
    skin = hex_rgb(look.skin_hex)
    fwd, side = R[:, 0], R[:, 1]
    caps = [(c - 0.025 * s * fwd, c + 0.02 * s * fwd, 0.021 * s, skin, HAND_ID)]
    for k, off in enumerate((-0.024, -0.008, 0.008, 0.024)):
        base = c + 0.04 * s * fwd + off * s * side
        length = (0.06, 0.07, 0.068, 0.055)[k] * s
        caps.append((base, base + length * fwd, 0.0075 * s, skin, HAND_ID))
    thumb0 = c - 0.005 * s * fwd + 0.03 * s * side
    caps.append((thumb0, thumb0 + 0.045 * s * _unit(fwd + side), 0.009 * s, skin, HAND_ID))
    return caps


def render_figure(raster: Raster, puppet: Puppet, pose: Pose, view: View, camera: Intrinsics, *, look=None,
                  light=None, hand=None, background_rgb=None, hidden=(), shadows=False):
    """Draw the figure (and hand or hands) into ``raster`` (a :class:`Raster` of ``camera``) over
    ``background_rgb`` (H, W, 3) float 0..1. Returns the :class:`FrameTruth`; the picture is ``raster.colour``
    (RGB float).

    hand : a :class:`Hand`, a sequence of them, or None. hidden : marker rows drawn without their colour (taped
    over, as a prop or cloth would hide them from this camera): their visible fraction is 0. shadows : cast the
    light's shadows on the figure (the hand's too).
    """
    look = look or Look()
    light = light or Light()
    raster.clear(background_rgb)
    R, t = view.R_cam_from_root, view.t_cam_from_root
    spheres, capsules = figure_primitives(puppet, pose, look)
    hands = () if hand is None else (hand,) if isinstance(hand, Hand) else tuple(hand)
    for h in hands:
        capsules = capsules + hand_primitives(h, look)
    hidden = set(int(m) for m in hidden)
    wood = Material(hex_rgb(look.wood_hex), look.wood_specular, 12.0)
    own = np.zeros(len(puppet.marker_joints))
    for centre, radius, rgb, pid in spheres:
        mat = Material(rgb, look.marker_specular, look.marker_shininess) if pid >= 0 else wood
        if pid in hidden:
            mat, pid = wood, BODY_ID
        covered = raster.sphere(R @ centre + t, radius, mat, light, pid)
        if pid >= 0:
            own[pid] = covered
    for a, b, radius, rgb, pid in capsules:
        mat = wood if pid == BODY_ID else Material(rgb, 0.1, 8.0)
        raster.capsule(R @ a + t, R @ b + t, radius, mat, light, pid)
    if shadows:
        raster.cast_shadows(light)
    markers_cam = np.array([s[0] for s in spheres if s[3] >= 0]) @ R.T + t
    px = camera.project(markers_cam)
    inside = (markers_cam[:, 2] > 0) & (px[:, 0] >= 0) & (px[:, 0] <= camera.width - 1) & (px[:, 1] >= 0) \
        & (px[:, 1] <= camera.height - 1)
    px[~inside] = np.nan
    counts = np.bincount(raster.ids[raster.ids >= 0].ravel(), minlength=len(own))[:len(own)]
    fraction = np.where(own > 0, counts / np.maximum(own, 1), 0.0)
    radius_px = camera.K[0, 0] * marker_radii(puppet, look) / np.maximum(markers_cam[:, 2], 1e-9)
    fraction[list(hidden)] = 0.0
    return FrameTruth(markers_cam, px, radius_px, fraction, inside & (fraction >= 0.5))
