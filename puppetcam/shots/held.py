"""The held-pose check: did the puppet really hold still between the shots?

When it did, the joint fit explains each shot about as well as that shot's own fit does: the joint fit has
fewer unknowns (one pose for all shots), so it leaves a little more residual, a chi-square amount of the pixel
noise. When a limb moved between shots no single pose fits all of them, and the joint fit's compromise leaves
that limb's markers clearly worse explained than a fit of the shot alone would. The check compares the two per
marker and per shot and reports "the puppet moved between shots N and M" with the markers that moved, as a value:
the caller decides (the app asks for the shot again; a script may drop it).

Each shot's own fit is a short warm start of the one-shot solve from the joint fit (the nearest pose that
explains that image alone), so the comparison is between neighbouring optima, not against a depth-flipped twin.

Thresholds are in units of the pixel noise variance (``noise_px``, the detection's standard deviation): the
excess of marker m in shot s is ``(|r_joint|^2 - |r_alone|^2) / noise_px^2``; under a held pose it is of the
order of a chi-square with two degrees of freedom less the share of the unknowns the shot's own fit frees (in
practice at most 7 in 450 held sets). A marker is flagged above 10 noise variances (a 1.6 px excess at 0.5 px
noise), a shot above 30 summed over its markers. Only limb markers count: the torso is rigid and placed by each
shot's own free view, so a torso marker the joint fit explains worse is a detection off (a partly covered
marker's biased centroid, seen on rendered shots), never a move of the pose. Tuned on seeds 0-149 of :mod:`puppetcam.synth.shots` (orbits
of 2 shots 20 and 90 degrees apart, 3 shots 45 apart, a turntable of 2 at 45); `puppetcam bench shots`
measures other seeds. With two shots a move along the epipolar direction of the two views changes nothing
either image cannot also show for one pose: such moves are undetectable in principle, which caps the detection
rate of two-shot sets; a third shot removes it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.puppet import Puppet
from ..solve import SolveResult, SolverOptions, build_problem
from ..solve.fitter import Fitter
from .shotset import ShotSet

DEFAULT_NOISE_PX = 0.5


@dataclass(frozen=True)
class HeldPoseOptions:
    """noise_px : the markers' pixel noise (standard deviation) the thresholds scale with; a real detector's is
        0.3-1 px (the joint fit's residuals cannot stand in: a moved limb inflates them)
    marker_excess : a marker is flagged when its excess (module docstring) exceeds this many noise variances
    shot_excess : a shot is flagged when its limb markers' summed excess exceeds this (catches a move spread over
        several markers, none alone above ``marker_excess``)"""

    noise_px: float = DEFAULT_NOISE_PX
    marker_excess: float = 10.0
    shot_excess: float = 30.0

    def __post_init__(self):
        for name in ("noise_px", "marker_excess", "shot_excess"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0 and math.isfinite(v)):
                raise ValueError(f"{name} must be a positive number, got {v!r}")


@dataclass(frozen=True)
class PoseMoved:
    """One finding: the puppet moved between two shots.

    shots : (a, b), 0-based indices into the shot set, a < b (messages count shots from 1, as the app shows them)
    joints : names of the markers that moved, worst first
    excess : per joint in ``joints``, its largest excess in noise variances
    """

    shots: tuple
    joints: tuple
    excess: tuple

    @property
    def message(self):
        a, b = self.shots
        return f"the puppet moved between shots {a + 1} and {b + 1} ({', '.join(self.joints)})"


@dataclass(frozen=True)
class HeldPoseCheck:
    """The verdict on a shot set's joint fit.

    excess : ndarray, shape (S, M), per shot and marker, how much worse the joint fit explains it than the shot's
        own fit, in noise variances (NaN where the marker is missing); torso markers are listed but never flagged
    alone_rms_px : (S,) each shot's own fit's RMS
    noise_px : the noise the thresholds were scaled with
    moved : tuple of :class:`PoseMoved` (empty: the pose was held)
    """

    excess: np.ndarray
    alone_rms_px: np.ndarray
    noise_px: float
    moved: tuple

    @property
    def held(self):
        return not self.moved

    @property
    def message(self):
        if not self.moved:
            return "the pose was held"
        return "; ".join(m.message for m in self.moved)

    def __bool__(self):
        return self.held


def fit_alone(puppet: Puppet, problem, joint: SolveResult, s, options: SolverOptions):
    """Shot ``s``'s own fit, warm from the joint fit: per-marker residuals (M,) in pixels, NaN where missing.

    problem : the joint fit's :class:`~puppetcam.solve.residuals.Problem` (one free view per shot). The LM runs
    directly (no covariance, no result value): the check needs the residuals only, and it runs on every solve.
    """
    sub = problem.for_cameras([s])
    fitter = Fitter(puppet, sub, options)
    view = joint.views[s]
    out = fitter.fit(fitter.state(joint.pose, view.R_cam_from_root[None], view.t_cam_from_root[None]),
                     max_iterations=options.warm_max_iterations)
    if out.residual_px is None or not np.isfinite(out.cost):
        return joint.residuals_px[s]  # no better fit found: no evidence of a move here
    res = np.full(problem.uv.shape[1], np.nan)
    res[sub.obs_marker] = np.linalg.norm(out.residual_px, axis=1)
    # a local fit can only improve on its start, up to the solver's tolerance
    return np.fmin(res, joint.residuals_px[s])


def check_held_pose(puppet: Puppet, shot_set: ShotSet, joint: SolveResult, *, options: HeldPoseOptions | None = None,
                    solver_options: SolverOptions | None = None) -> HeldPoseCheck:
    """Compare the joint fit of a shot set with each shot's own fit (module docstring).

    joint : the successful joint fit of ``shot_set`` (one view per shot)
    """
    options = options or HeldPoseOptions()
    solver_options = solver_options or SolverOptions()
    if not joint or len(joint.views) != len(shot_set):
        raise ValueError("joint must be a successful fit of the shot set with one view per shot")
    S = len(shot_set)
    r_joint = np.asarray(joint.residuals_px, dtype=float)
    problem = build_problem(puppet, shot_set.points_px, shot_set.cameras)
    r_alone = np.stack([fit_alone(puppet, problem, joint, s, solver_options) for s in range(S)])
    seen = np.isfinite(shot_set.points_px[..., 0])
    noise = options.noise_px
    excess = np.where(seen, (r_joint ** 2 - r_alone ** 2) / noise ** 2, np.nan)
    # the torso is rigid and its place is each shot's free view: a torso marker that disagrees is a detection
    # off (a partly covered marker's centroid), never a move of the pose
    limb = ~np.array([puppet.rigid_joints()[i] for i in puppet.marker_joints])
    limb_excess = np.where(limb, np.nan_to_num(excess), 0.0)
    flagged_marker = limb_excess > options.marker_excess
    flagged_shot = limb_excess.sum(axis=1) > options.shot_excess
    moved = _findings(puppet, np.where(limb, excess, np.nan), flagged_marker, flagged_shot)
    alone_rms = np.array([math.sqrt(float(np.mean(r[seen[s]] ** 2))) for s, r in enumerate(r_alone)])
    excess.setflags(write=False)
    return HeldPoseCheck(excess, alone_rms, noise, tuple(moved))


def _findings(puppet, excess, flagged_marker, flagged_shot):
    """Group the flagged markers by the pair of shots they moved between."""
    names = puppet.marker_names
    S = excess.shape[0]
    pairs = {}
    e = np.nan_to_num(excess, nan=-np.inf)
    for s in np.flatnonzero(flagged_shot):
        if not flagged_marker[s].any():  # a move spread thinly: name the shot's worst markers
            worst = [m for m in np.argsort(-e[s])[:2] if np.isfinite(e[s, m])]
            flagged_marker[s, worst] = True
    for m in np.flatnonzero(flagged_marker.any(axis=0)):
        worst = int(np.argmax(e[:, m]))
        others = [s for s in range(S) if s != worst]
        seen = [s for s in others if np.isfinite(e[s, m])] or others
        partner = min(seen, key=lambda s: e[s, m])  # a shot that saw the marker and agrees with it best
        pair = (min(worst, partner), max(worst, partner))
        pairs.setdefault(pair, []).append((float(e[worst, m]), names[m]))
    out = []
    for pair, items in sorted(pairs.items()):
        items.sort(reverse=True)
        out.append(PoseMoved(pair, tuple(n for _, n in items), tuple(x for x, _ in items)))
    return out
