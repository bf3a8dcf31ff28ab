"""Would another shot help? Which limbs a joint fit still leaves ambiguous, and from which side a shot settles them.

A limb marker seen in one shot only lies somewhere on that shot's ray: its limb can point toward or away from
the camera (:class:`puppetcam.solve.flips.LimbFlipper` counts the configurations). A marker seen in two shots
whose views are nearly the same is measured in principle but poorly: the fit's posterior uncertainty
(``joint_std_mm``) says so. Either way the cure is a view from the side of the line of sight, and a limb is best
seen from its own side (the torso does not hide it there), so the advice turns the camera about the puppet's
vertical axis toward the limb's side of the figure.

Pure numpy, no Qt: the app's shot mode shows :attr:`ShotAdvice.text`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..solve.fitter import skeleton
from ..solve.flips import LimbFlipper
from ..solve.flips import limbs as puppet_limbs

UNSURE_FRACTION = 0.03  # a joint known to no better than this share of the height is not settled (the fit check's)
MIN_BASELINE_DEG = 10  # a marker seen only from views closer together than this is measured in depth poorly
TURN_DEG = 45  # a view this far around the figure settles a depth choice well (docs/shots.md: 45-90 all do)


@dataclass(frozen=True)
class ShotAdvice:
    """What another shot would settle.

    limbs : names of the limbs still ambiguous ("left arm"), in the puppet's limb order; () when all are settled
    side : "left", "right" or "either": the puppet's side to turn the camera toward ("" when nothing is ambiguous)
    turn_deg : how far to turn the camera about the figure (0 when nothing is ambiguous)
    azimuth_deg : where the last view looks from, degrees about the figure's vertical axis from its front
        (positive toward its left), NaN when unknown
    text : the advice in a sentence
    """

    limbs: tuple
    side: str
    turn_deg: float
    azimuth_deg: float
    text: str

    @property
    def helps(self):
        return bool(self.limbs)


def figure_frame(puppet, joints):
    """(left, up, front) unit vectors of the figure's torso, from its joint positions ``joints`` (N, 3) in any
    frame: left from the right limbs' roots to the left ones', up from the root to the torso's highest joint."""
    flipper_limbs = puppet_limbs(puppet)
    left = [lb.joints[1] for lb in flipper_limbs if lb.name.startswith("left")]
    right = [lb.joints[1] for lb in flipper_limbs if lb.name.startswith("right")]
    rigid = [i for i, r in enumerate(puppet.rigid_joints()) if r]
    rest = skeleton(puppet).forward(np.broadcast_to(np.eye(3), (len(puppet.joints), 3, 3)).copy())[1]
    top = max(rigid, key=lambda i: rest[i, 1] - rest[0, 1]) if rigid else 0
    up = joints[top] - joints[0]
    side = (joints[left].mean(axis=0) - joints[right].mean(axis=0)) if left and right else np.cross(up, [0, 0, 1.0])
    up = up / (np.linalg.norm(up) or 1.0)
    side = side - up * (side @ up)
    side = side / (np.linalg.norm(side) or 1.0)
    return side, up, np.cross(side, up)


def view_azimuth_deg(puppet, result, view_index):
    """Where view ``view_index`` of ``result`` looks from: degrees about the figure's vertical axis from its
    front, positive toward the figure's left (90: the camera sees its left side)."""
    view = result.views[view_index]
    if view is None or result.pose is None:
        return math.nan
    joints = skeleton(puppet).forward(result.pose.R_local)[1]  # (N, 3) in the root frame
    left, _, front = figure_frame(puppet, joints)
    camera = -view.R_cam_from_root.T @ view.t_cam_from_root
    d = camera - joints.mean(axis=0)
    return math.degrees(math.atan2(float(d @ left), float(d @ front)))


def _narrow_markers(puppet, points_px, result):
    """(M,) bool: markers seen by two views or more, all from within MIN_BASELINE_DEG of each other as seen
    from the marker (the same place twice: the depth is still open)."""
    markers = skeleton(puppet).marker_positions(result.pose.R_local)  # (M, 3) root frame
    centres = np.stack([-v.R_cam_from_root.T @ v.t_cam_from_root for v in result.views])  # (S, 3)
    seen = np.isfinite(points_px[:, :, 0])  # (S, M)
    out = np.zeros(seen.shape[1], dtype=bool)
    cos_limit = math.cos(math.radians(MIN_BASELINE_DEG))
    for m in np.flatnonzero(seen.sum(axis=0) >= 2):
        d = centres[seen[:, m]] - markers[m]
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        out[m] = (d @ d.T).min() > cos_limit
    return out


def shot_advice(puppet, points_px, cameras, result, *, flipper=None) -> ShotAdvice:
    """Which limbs of a joint fit are still ambiguous and which way to turn the camera for the next shot.

    Parameters
    ----------
    puppet : Puppet
    points_px : ndarray, shape (S, M, 2)
        The points the fit was solved from (one row per shot and live frame), NaN where missing.
    cameras : sequence of S Intrinsics
    result : SolveResult
        The joint fit (one view per row of ``points_px``); the last view is the camera as it stands now.
    flipper : LimbFlipper, optional
        One already made for these points and cameras.

    Returns
    -------
    ShotAdvice
        A limb is ambiguous when it has more than one depth configuration that gives the same images, or when one
        of its joints is known to no better than 3 % of the height, or when a marker of it is seen only from
        views less than 10 degrees apart (a shot and the live frame from the same place).

    Examples
    --------
    >>> import numpy as np
    >>> import puppetcam
    >>> from puppetcam.shots import shot_advice, solve_shots
    >>> from puppetcam.synth.shots import orbit_shots
    >>> puppet = puppetcam.default_puppet()
    >>> shots = orbit_shots(puppet, np.random.default_rng(3), n_shots=1).shot_set
    >>> out = solve_shots(puppet, shots)
    >>> advice = shot_advice(puppet, shots.points_px, shots.cameras, out.result)
    >>> advice.helps, advice.turn_deg
    (True, 45.0)
    >>> two = orbit_shots(puppet, np.random.default_rng(3), n_shots=2, spacing_deg=45).shot_set
    >>> shot_advice(puppet, two.points_px, two.cameras, solve_shots(puppet, two).result).text
    'every limb is settled: another shot would add little'
    """
    points_px = np.asarray(points_px, dtype=float)
    if points_px.ndim != 3 or points_px.shape[0] != len(cameras):
        raise ValueError(f"points_px must have shape (S, M, 2) with one row per camera ({len(cameras)}), "
                         f"got {points_px.shape}")
    if result is None or result.pose is None or any(v is None for v in result.views):
        return ShotAdvice((), "", 0.0, math.nan, "no joint fit yet")
    flipper = flipper or LimbFlipper(puppet, points_px, cameras)
    std = None if result.joint_std_mm is None else np.asarray(result.joint_std_mm, dtype=float)
    limit_mm = UNSURE_FRACTION * puppet.height_m * 1000
    ambiguous = []
    for c in flipper.choices(result):
        unsure = std is not None and np.nan_to_num(std[list(c.limb.joints[1:])], nan=0.0).max() > limit_mm
        if c.n_choices > 1 or unsure:
            ambiguous.append(c.limb.name)
    narrow = _narrow_markers(puppet, points_px, result)
    ambiguous += [lb.name for lb in flipper.limbs
                                                 if lb.name not in ambiguous and narrow[list(lb.markers)].any()]
    ambiguous.sort(key=[lb.name for lb in flipper.limbs].index)
    azimuth = view_azimuth_deg(puppet, result, len(result.views) - 1)
    if not ambiguous:
        return ShotAdvice((), "", 0.0, azimuth, "every limb is settled: another shot would add little")
    sides = {n.split()[0] for n in ambiguous if n.split()[0] in ("left", "right")}
    side = sides.pop() if len(sides) == 1 else "either"
    if side == "either" and math.isfinite(azimuth) and abs(azimuth) > 20:
        side = "right" if azimuth > 0 else "left"  # the camera is off to one side: swing it across the front
    where = "either side" if side == "either" else f"the puppet's {side}"
    text = (f"{', '.join(ambiguous)} still ambiguous in depth: take another shot with the camera turned "
            f"~{TURN_DEG} degrees to {where}")
    return ShotAdvice(tuple(ambiguous), side, float(TURN_DEG), azimuth, text)
