"""Solving a shot set: every shot its own free view (or a locked rig's shots of one moment one block), one
shared pose, then the held-pose check.

The solver already fits several uncalibrated cameras sharing one pose, one free view (6 unknowns) each; a shot
set is exactly that with one "camera" per shot, each with its camera's intrinsics. A set of one shot is a
one-camera solve (ranked hypotheses, limbs ambiguous in depth) and the result says so.

With a locked rig (:class:`~puppetcam.shots.ShotRig`), the shots its cameras took at one moment share one pose
block through the rig's fixed relative poses (:mod:`puppetcam.shots.rig`). When every shot is of one such
moment that is the multi-camera solver's locked-rig mode itself; a mix is started from the all-free-view fit
(its cold start ranks the depth choices) and refined with the rig's blocks, which leaves 6 unknowns per moment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..model.puppet import Puppet
from ..model.views import Rig
from ..solve import SolveResult, SolverOptions, build_problem, solve
from ..solve.fitter import Fitter, failed_result
from ..solve.residuals import Problem
from ..solve.state import State
from .held import HeldPoseCheck, HeldPoseOptions, check_held_pose
from .rig import ShotBlocks, ShotRig, shot_blocks
from .shotset import ShotSet, check_puppet

MIN_FREE_MARKERS = 3  # a free view needs three markers; a rig shot may see fewer, its block's others place it


@dataclass(frozen=True)
class ShotsResult:
    """A shot set's joint fit; falsy when the fit failed.

    result : the :class:`~puppetcam.solve.SolveResult` of all shots together: ``views[s]`` is shot s's view,
        ``residuals_px[s]`` its markers' errors
    single_view : True for a set of one shot, solved as one view (``result.hypotheses`` ranks the depth choices)
    blocks : which pose block each shot's view went through (:class:`~puppetcam.shots.rig.ShotBlocks`; every
        shot its own unless a locked rig was given)
    held : the held-pose check (None for one shot, or when the fit failed)
    message : what happened, in a sentence or two (the joint fit's message, then the check's verdict)
    """

    result: SolveResult
    single_view: bool
    held: HeldPoseCheck | None
    message: str
    blocks: ShotBlocks | None = None

    @property
    def moved(self):
        """The :class:`~puppetcam.shots.PoseMoved` findings of the check (empty when the pose was held)."""
        return () if self.held is None else self.held.moved

    def __bool__(self):
        return bool(self.result)


def solve_shots(puppet: Puppet, shot_set: ShotSet, *, options: SolverOptions | None = None,
                held: HeldPoseOptions | None = None, start=None, rig: ShotRig | None = None) -> ShotsResult:
    """Fit ``puppet`` to all shots of a held pose together and check that the pose was held.

    Parameters
    ----------
    puppet : Puppet
        The figure the shots were taken of (its marker rows are the shots' rows).
    shot_set : ShotSet
        The shots; each gets its own free view, shots of one camera share that camera's intrinsics.
    options : SolverOptions, optional
        The solver's settings.
    held : HeldPoseOptions, optional
        The held-pose check's pixel noise and thresholds.
    start : SolveResult or (Pose, views), optional
        A warm start (one view per shot), e.g. the previous joint fit when a shot was added.
    rig : ShotRig, optional
        A locked rig: shots of one ``moment`` taken by two or more of its cameras share one pose block with the
        rig's relative poses fixed; every other shot keeps a free view.

    Returns
    -------
    ShotsResult
        The joint fit, the check, and a message; falsy when the fit failed.

    Raises
    ------
    ValueError
        ``shot_set`` is not a ShotSet, its shots are of another puppet, or ``rig`` is not a ShotRig.

    Examples
    --------
    >>> import numpy as np
    >>> import puppetcam
    >>> from puppetcam.shots import solve_shots
    >>> from puppetcam.synth.shots import orbit_shots
    >>> puppet = puppetcam.default_puppet()
    >>> synthetic = orbit_shots(puppet, np.random.default_rng(3), n_shots=3, spacing_deg=45)
    >>> out = solve_shots(puppet, synthetic.shot_set)
    >>> bool(out), len(out.result.views), out.moved
    (True, 3, ())
    """
    if not isinstance(shot_set, ShotSet):
        raise ValueError(f"shot_set must be a ShotSet, got {type(shot_set).__name__}")
    options = options or SolverOptions()
    held = held or HeldPoseOptions()
    if not isinstance(held, HeldPoseOptions):
        raise ValueError(f"held must be a HeldPoseOptions or None, got {type(held).__name__}")
    weights = shot_weights(shot_set, held)
    if weights is not None:
        # a blurrier camera's shots weigh less: everything runs on pixels scaled to the reference noise (the
        # geometry is unchanged, see weighted_shots), the figures handed out are in each camera's own pixels
        out = solve_shots(puppet, weighted_shots(shot_set, weights), options=options,
                          held=replace(held, camera_noise_px=()), start=start, rig=rig)
        return _unweighted(out, shot_set, weights, held)
    result, blocks = fit_shots(puppet, shot_set, options=options, start=start, rig=rig)
    if len(shot_set) == 1:
        note = "one shot: solved as one view, so each limb may point toward or away from the camera; " \
               "another shot from 30 degrees or more to the side settles it"
        return ShotsResult(replace(result, message=f"{result.message}; {note}"), True, None, note, blocks)
    if not result:
        return ShotsResult(result, False, None, f"the shots could not be fitted together: {result.message}", blocks)
    together = _together(blocks)
    if blocks.n_blocks == 1:
        note = "all shots were taken at one moment by the rig: there is no other moment to check the held pose against"
        return ShotsResult(result, False, None, f"{len(shot_set)} shots fitted together{together}, RMS "
                                                f"{result.rms_px:.2f} px; {note}", blocks)
    check = check_held_pose(puppet, shot_set, result, options=held, solver_options=options, blocks=blocks)
    message = f"{len(shot_set)} shots fitted together{together}, RMS {result.rms_px:.2f} px; {check.message}"
    return ShotsResult(result, False, check, message, blocks)


def fit_shots(puppet: Puppet, shot_set: ShotSet, *, options: SolverOptions | None = None, start=None,
              rig: ShotRig | None = None):
    """The joint fit of :func:`solve_shots` without the held-pose check: (SolveResult, ShotBlocks).

    Every shot a free view (the solver's free-view mode), all shots of one rig moment (its locked-rig mode),
    or a mix (the free-view fit placed into the blocks and refined). Same arguments as :func:`solve_shots`.
    """
    if not isinstance(shot_set, ShotSet):
        raise ValueError(f"shot_set must be a ShotSet, got {type(shot_set).__name__}")
    check_puppet(shot_set, puppet)
    options = options or SolverOptions()
    blocks = shot_blocks(shot_set, rig)
    if not blocks.any_locked:
        result = solve(puppet, shot_set.points_px, shot_set.cameras, start=start, options=options)
    elif blocks.n_blocks == 1:
        # one moment of the rig and nothing else: the multi-camera solver's own locked-rig mode
        sub = Rig(blocks.R_cam_from_block, blocks.t_cam_from_block)
        result = solve(puppet, shot_set.points_px, shot_set.cameras, rig=sub, start=start, options=options)
    else:
        result = _solve_mixed(puppet, shot_set, blocks, options, start)
    return result, blocks


def shot_weights(shot_set: ShotSet, held: HeldPoseOptions):
    """(S,) per shot ``held.noise_px`` / its camera's noise, or None when every shot has the reference noise."""
    w = np.array([held.noise_px / held.noise_for(s.camera_id) for s in shot_set])
    return None if np.all(w == 1.0) else w


def weighted_shots(shot_set: ShotSet, weights) -> ShotSet:
    """The shots with each one's pixel offsets from its principal point, and its camera's focal lengths, scaled
    by ``weights[s]``: the same normalised image points (so the same geometry and the same optimum of one shot
    alone), with residuals ``weights[s]`` times as large, i.e. weighted in a joint least-squares fit."""
    shots = []
    for s, w in zip(shot_set, weights):
        cam = s.intrinsics
        K = cam.K.copy()
        K[:2, :2] *= w
        c = cam.K[:2, 2]
        shots.append(s.replace(points_px=c + (s.points_px - c) * w,
                               intrinsics=type(cam)(K, cam.dist, cam.width, cam.height, cam.calibrated)))
    return ShotSet(tuple(shots))


def _unweighted(out: ShotsResult, shot_set, weights, held):
    """``out`` of the weighted shots with its residuals back in each camera's own pixels."""
    r = out.result
    if r.residuals_px is not None and len(r.residuals_px) == len(weights):
        res = np.asarray(r.residuals_px) / weights[:, None]
        seen = np.isfinite(res)
        rms = float(np.sqrt(np.mean(res[seen] ** 2))) if seen.any() else r.rms_px
        r = replace(r, residuals_px=res, rms_px=rms)
    check = out.held
    if check is not None:
        check = replace(check, alone_rms_px=check.alone_rms_px / weights,
                        shot_noise_px=np.array([held.noise_for(s.camera_id) for s in shot_set]))
    message = out.message
    if r is not out.result and math.isfinite(out.result.rms_px):
        message = message.replace(f"RMS {out.result.rms_px:.2f} px", f"RMS {r.rms_px:.2f} px")
    return replace(out, result=r, held=check, message=message)


def _together(blocks):
    moments = [u for u, lock in zip(blocks.units, blocks.locked) if lock]
    if not moments:
        return ""
    listed = "; ".join(", ".join(str(s + 1) for s in u) for u in moments)
    return f" (the rig's shots {listed} locked together)" if len(moments) == 1 else \
        f" (the rig's shots locked together by moment: {listed})"


def joint_problem(puppet: Puppet, shot_set: ShotSet, blocks: ShotBlocks) -> Problem:
    """The solver's :class:`~puppetcam.solve.residuals.Problem` of all shots with ``blocks``' pose blocks."""
    free = build_problem(puppet, shot_set.points_px, shot_set.cameras)
    if not blocks.any_locked:
        return free
    return Problem(free.uv, free.observed, free.focal_px, blocks.cam_block, blocks.R_cam_from_block,
                   blocks.t_cam_from_block, locked=True)


def block_state(pose, views, blocks: ShotBlocks, use=None):
    """The solver state of ``pose`` with each block placed by one of its shots' ``views`` (camera from root):
    the first shot of the block in ``use`` (all shots when None) that has a view."""
    B = blocks.n_blocks
    R = np.empty((B, 3, 3))
    t = np.empty((B, 3))
    for b, members in enumerate(blocks.units):
        s = next(s for s in members if (use is None or s in use) and views[s] is not None)
        Rc, tc = blocks.R_cam_from_block[s], blocks.t_cam_from_block[s]
        # camera = Rc (R_b p + t_b) + tc
        R[b] = Rc.T @ views[s].R_cam_from_root
        t[b] = Rc.T @ (views[s].t_cam_from_root - tc)
    return State.from_pose(pose, R, t)


def _solve_mixed(puppet, shot_set, blocks, options, start):
    """Locked moments among free shots: the all-free fit (or ``start``) placed into the blocks, then refined."""
    problem = joint_problem(puppet, shot_set, blocks)
    fitter = Fitter(puppet, problem, options)
    too_few = fitter.too_few_markers()
    if too_few is not None:
        return too_few
    found = [s.n_found for s in shot_set]
    if start is not None:
        pose, views = (start.pose, start.views) if isinstance(start, SolveResult) else start
        if pose is None or len(views) != len(shot_set):
            raise ValueError(f"start must be a fit with one view per shot ({len(shot_set)}), got "
                             f"{len(views)} view(s)" if pose is not None else "start is a failed fit with no pose")
        out = fitter.fit(block_state(pose, views, blocks), max_iterations=options.warm_max_iterations)
        result = fitter.result(out, method="warm")
        if result or not options.cold_fallback:
            return replace(result, root_in_rig=None)
    # the free-view fit of every shot that can have a free view; a block of rig shots needs one of them
    use = [s for s in range(len(shot_set)) if found[s] >= MIN_FREE_MARKERS or not blocks.locked[blocks.unit_of(s)]]
    placed = {blocks.unit_of(s) for s in use}
    unplaced = [u for u in range(blocks.n_blocks) if u not in placed]
    if unplaced:
        shots = ", ".join(str(s + 1) for s in blocks.units[unplaced[0]])
        return failed_result(problem, f"the rig's shots {shots} each see fewer than {MIN_FREE_MARKERS} markers: "
                                      "nothing places them; take them again", int(problem.obs_camera.size), "none")
    free = solve(puppet, shot_set.points_px[use], [shot_set.cameras[s] for s in use], options=options)
    if free.pose is None:
        return replace(free, views=(None,) * len(shot_set), residuals_px=np.full(problem.observed.shape, np.nan))
    views = [None] * len(shot_set)
    for k, s in enumerate(use):
        views[s] = free.views[k]
    out = fitter.fit(block_state(free.pose, views, blocks, use=set(use)))
    return replace(fitter.result(out, method=f"{free.method}+rig"), root_in_rig=None)
