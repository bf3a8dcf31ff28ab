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

Where the move happened is not read from which shot explains a marker worst: every shot explains a moved marker
better alone (one view can put a limb at any depth), and the view that sees the joint compromise most obliquely
shows the largest excess, whichever side of the move it is on (on 3-shot orbits of seeds 1000-1199 that named
the shots either side of the move in 14 of 189 flagged sets). Once something is flagged, each cut of the shots into before and after (in the order
taken) is fitted as two poses, and the cut that explains the limb markers best is where the puppet moved (189
of 189; :func:`_findings`).

With a locked rig, the shots its cameras took at one moment are one unit: they cannot disagree about the pose
(they saw the same instant), so the unit is fitted alone as a whole (its rig kept) and a move is always named
between shots of two different moments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.puppet import Puppet
from ..solve import SolveResult, SolverOptions, build_problem
from ..solve.fitter import Fitter
from ..solve.residuals import Problem
from ..solve.state import State
from .shotset import ShotSet

DEFAULT_NOISE_PX = 0.5


@dataclass(frozen=True)
class HeldPoseOptions:
    """noise_px : the markers' pixel noise (standard deviation) the thresholds scale with; a real detector's is
        0.3-1 px (the joint fit's residuals cannot stand in: a moved limb inflates them)
    marker_excess : a marker is flagged when its excess (module docstring) exceeds this many noise variances
    shot_excess : a shot is flagged when its limb markers' summed excess exceeds this (catches a move spread over
        several markers, none alone above ``marker_excess``)
    camera_noise_px : per camera id its own pixel noise (a mapping, kept as sorted (id, px) pairs) where cameras
        differ, e.g. a blurrier or smaller-sensor one; the others have ``noise_px``. ``solve_shots`` then weighs
        each shot by 1 / its camera's noise in the joint fit (a blurrier camera's shots pull less) and scales
        each shot's thresholds with its own noise"""

    noise_px: float = DEFAULT_NOISE_PX
    marker_excess: float = 10.0
    shot_excess: float = 30.0
    camera_noise_px: tuple = ()

    def __post_init__(self):
        for name in ("noise_px", "marker_excess", "shot_excess"):
            _check_positive(name, getattr(self, name))
        pairs = self.camera_noise_px
        if isinstance(pairs, dict):
            pairs = pairs.items()
        try:
            pairs = tuple(sorted((str(k), v) for k, v in pairs))
        except (TypeError, ValueError):
            raise ValueError("camera_noise_px must map camera ids to pixel noise, e.g. {'cam1': 1.5}, got "
                             f"{self.camera_noise_px!r:.80}") from None
        for cid, v in pairs:
            _check_positive(f"camera_noise_px[{cid!r}]", v)
        object.__setattr__(self, "camera_noise_px", tuple((cid, float(v)) for cid, v in pairs))

    def noise_for(self, camera_id):
        """The pixel noise of ``camera_id``: its own when given, else ``noise_px``."""
        return dict(self.camera_noise_px).get(camera_id, float(self.noise_px))


def _check_positive(name, v):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0 and math.isfinite(v)):
        raise ValueError(f"{name} must be a positive number, got {v!r}")


@dataclass(frozen=True)
class PoseMoved:
    """One finding: the puppet moved between two shots.

    shots : (a, b), 0-based indices into the shot set, a < b (messages count shots from 1, as the app shows them)
    joints : names of the markers that moved, worst first
    excess : per joint in ``joints``, how much better the two poses either side of the move explain it than the
        joint fit, in noise variances summed over the shots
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
    shot_noise_px : (S,) each shot's own noise where cameras differ (``HeldPoseOptions.camera_noise_px``; the
        excess is then in units of each shot's own noise variance), else None
    moved : tuple of :class:`PoseMoved` (empty: the pose was held)
    """

    excess: np.ndarray
    alone_rms_px: np.ndarray
    noise_px: float
    moved: tuple
    shot_noise_px: np.ndarray | None = None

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


def fit_alone(puppet: Puppet, problem, joint: SolveResult, shots, options: SolverOptions):
    """The fit of ``shots`` alone (one shot index, or a tuple of shots: a locked rig moment's, or any subset),
    warm from the joint fit, their pose blocks kept as in ``problem``: per-marker residuals (len(shots), M) in
    pixels, NaN where missing (shape (M,) for one index).

    problem : the joint fit's :class:`~puppetcam.solve.residuals.Problem`. The LM runs directly (no covariance,
    no result value): the check needs the residuals only, and it runs on every solve.
    """
    one = np.ndim(shots) == 0
    idx = [int(shots)] if one else [int(s) for s in shots]
    Rc, tc = problem.R_cam_from_rig[idx], problem.t_cam_from_rig[idx]
    first, block = np.unique(problem.cam_block[idx], return_index=True, return_inverse=True)[1:]
    sub = Problem(problem.uv[idx], problem.observed[idx], problem.focal_px[idx], block, Rc, tc,
                  locked=len(first) < len(idx))
    fitter = Fitter(puppet, sub, options)
    # each block's own frame from its first shot's camera: camera = Rc (R_b p + t_b) + tc
    R_b = np.stack([Rc[k].T @ joint.views[idx[k]].R_cam_from_root for k in first])
    t_b = np.stack([Rc[k].T @ (joint.views[idx[k]].t_cam_from_root - tc[k]) for k in first])
    out = fitter.fit(State.from_pose(joint.pose, R_b, t_b), max_iterations=options.warm_max_iterations)
    r_joint = np.asarray(joint.residuals_px, dtype=float)[idx]
    if out.residual_px is None or not np.isfinite(out.cost):
        res = r_joint  # no better fit found: no evidence of a move here
    else:
        res = np.full(r_joint.shape, np.nan)
        res[sub.obs_camera, sub.obs_marker] = np.linalg.norm(out.residual_px, axis=1)
        # a local fit can only improve on its start, up to the solver's tolerance
        res = np.fmin(res, r_joint)
    return res[0] if one else res


def check_held_pose(puppet: Puppet, shot_set: ShotSet, joint: SolveResult, *, options: HeldPoseOptions | None = None,
                    solver_options: SolverOptions | None = None, blocks=None) -> HeldPoseCheck:
    """Compare the joint fit of a shot set with each shot's own fit (module docstring).

    joint : the successful joint fit of ``shot_set`` (one view per shot)
    blocks : the :class:`~puppetcam.shots.rig.ShotBlocks` the joint fit used (None: a free view per shot); a
        locked rig moment's shots are fitted alone together
    """
    options = options or HeldPoseOptions()
    solver_options = solver_options or SolverOptions()
    if not joint or len(joint.views) != len(shot_set):
        raise ValueError("joint must be a successful fit of the shot set with one view per shot")
    S = len(shot_set)
    r_joint = np.asarray(joint.residuals_px, dtype=float)
    if blocks is None:
        problem = build_problem(puppet, shot_set.points_px, shot_set.cameras)
        units = tuple((s,) for s in range(S))
    else:
        from .solve import joint_problem  # solve imports this module

        problem = joint_problem(puppet, shot_set, blocks)
        units = blocks.units
    r_alone = np.full(r_joint.shape, np.nan)
    for members in units:
        r_alone[list(members)] = fit_alone(puppet, problem, joint, members, solver_options)
    seen = np.isfinite(shot_set.points_px[..., 0])
    # each shot's excess in its own camera's noise variance (solve_shots has already weighted the fit)
    noise = np.array([options.noise_for(s.camera_id) for s in shot_set])
    excess = np.where(seen, (r_joint ** 2 - r_alone ** 2) / noise[:, None] ** 2, np.nan)
    # the torso is rigid and its place is each shot's free view: a torso marker that disagrees is a detection
    # off (a partly covered marker's centroid), never a move of the pose
    rigid = puppet.rigid_joints()
    limb = ~np.array([rigid[i] for i in puppet.marker_joints])
    limb_excess = np.where(limb, np.nan_to_num(excess), 0.0)
    flagged_marker = limb_excess > options.marker_excess
    flagged_shot = limb_excess.sum(axis=1) > options.shot_excess
    moved = ()
    if flagged_marker.any() or flagged_shot.any():
        moved = _findings(puppet, problem, joint, units, r_joint, r_alone, seen & limb, flagged_marker,
                          flagged_shot, noise, options, solver_options)
    alone_rms = np.array([math.sqrt(float(np.mean(r[seen[s]] ** 2))) for s, r in enumerate(r_alone)])
    excess.setflags(write=False)
    uniform = bool(np.all(noise == options.noise_px))
    return HeldPoseCheck(excess, alone_rms, float(options.noise_px), tuple(moved), None if uniform else noise)


def _findings(puppet, problem, joint, units, r_joint, r_alone, limb_seen, flagged_marker, flagged_shot, noise,
              options, solver_options):
    """Where the puppet moved and which markers moved, once the check flagged something.

    Every shot explains a moved marker better alone than jointly (one view can put a limb at any depth), so the
    shot that explains it worst says little about when the move happened: whichever view sees the joint
    compromise most obliquely does. Instead, each place the shot sequence can be cut in two (between two units,
    in the order taken) is tried: the shots before and after the cut are fitted apart (warm from the joint fit)
    and the cut whose two fits explain the limb markers best is where the puppet moved. The markers named are
    the flagged ones seen on both sides that the cut explains (their summed improvement above ``marker_excess``),
    each between the last shot before the cut and the first after it that saw it. One cut: a puppet moved twice
    is named once.
    """
    names = puppet.marker_names
    noise2 = noise[:, None] ** 2
    best = None
    for k in range(1, len(units)):
        before = tuple(s for u in units[:k] for s in u)
        after = tuple(s for u in units[k:] for s in u)
        r_split = np.empty_like(r_joint)
        for part in (before, after):
            # one unit apart is its own fit, already made
            r_split[list(part)] = (r_alone[list(part)] if any(set(part) == set(u) for u in units)
                                   else fit_alone(puppet, problem, joint, part, solver_options))
        gain = (np.where(limb_seen, r_joint ** 2 - np.nan_to_num(r_split, nan=0.0) ** 2, 0.0) / noise2).sum(axis=0)
        if best is None or gain.sum() > best[2].sum():
            best = (before, after, gain)
    before, after, gain = best
    # a marker seen on one side of the cut only cannot show a move across it
    both = limb_seen[list(before)].any(axis=0) & limb_seen[list(after)].any(axis=0)
    candidates = np.flatnonzero(flagged_marker.any(axis=0) & both)
    named = [m for m in candidates if gain[m] > options.marker_excess]
    if not named:  # a move spread thinly, or only partly explained by the cut: its clearest markers
        pool = next(p for p in (candidates, np.flatnonzero(both), np.flatnonzero(flagged_marker.any(axis=0)),
                                np.flatnonzero(limb_seen.any(axis=0))) if len(p))
        named = sorted(pool, key=lambda m: -gain[m])[:1 if len(candidates) else 2]
    pairs = {}
    for m in sorted(named, key=lambda m: -gain[m]):
        # flagged, so never silently dropped: the cut itself when one side did not see it
        a = [s for s in before if limb_seen[s, m]] or [max(before)]
        b = [s for s in after if limb_seen[s, m]] or [min(after)]
        pairs.setdefault((max(a), min(b)), []).append(m)
    out = []
    for pair, markers in sorted(pairs.items()):
        out.append(PoseMoved(pair, tuple(names[m] for m in markers), tuple(float(gain[m]) for m in markers)))
    return tuple(out)
