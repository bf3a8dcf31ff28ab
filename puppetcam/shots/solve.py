"""Solving a shot set: every shot its own free view, one shared pose, then the held-pose check.

The solver already fits several uncalibrated cameras sharing one pose, one free view (6 unknowns) each; a shot
set is exactly that with one "camera" per shot, each with its camera's intrinsics. A set of one shot is a
one-camera solve (ranked hypotheses, limbs ambiguous in depth) and the result says so.

Not done yet: a locked rig among cameras that fired together (their shots could share one pose block with the
rig's fixed relative poses); today every shot gets a free view, which is correct but spends 6 unknowns per shot.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..model.puppet import Puppet
from ..solve import SolveResult, SolverOptions, solve
from .held import HeldPoseCheck, HeldPoseOptions, check_held_pose
from .shotset import ShotSet, check_puppet


@dataclass(frozen=True)
class ShotsResult:
    """A shot set's joint fit; falsy when the fit failed.

    result : the :class:`~puppetcam.solve.SolveResult` of all shots together: ``views[s]`` is shot s's view,
        ``residuals_px[s]`` its markers' errors
    single_view : True for a set of one shot, solved as one view (``result.hypotheses`` ranks the depth choices)
    held : the held-pose check (None for one shot, or when the fit failed)
    message : what happened, in a sentence or two (the joint fit's message, then the check's verdict)
    """

    result: SolveResult
    single_view: bool
    held: HeldPoseCheck | None
    message: str

    @property
    def moved(self):
        """The :class:`~puppetcam.shots.PoseMoved` findings of the check (empty when the pose was held)."""
        return () if self.held is None else self.held.moved

    def __bool__(self):
        return bool(self.result)


def solve_shots(puppet: Puppet, shot_set: ShotSet, *, options: SolverOptions | None = None,
                held: HeldPoseOptions | None = None, start=None) -> ShotsResult:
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

    Returns
    -------
    ShotsResult
        The joint fit, the check, and a message; falsy when the fit failed.

    Raises
    ------
    ValueError
        ``shot_set`` is not a ShotSet, or its shots are of another puppet.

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
    check_puppet(shot_set, puppet)
    options = options or SolverOptions()
    result = solve(puppet, shot_set.points_px, shot_set.cameras, start=start, options=options)
    if len(shot_set) == 1:
        note = "one shot: solved as one view, so each limb may point toward or away from the camera; " \
               "another shot from 30 degrees or more to the side settles it"
        return ShotsResult(replace(result, message=f"{result.message}; {note}"), True, None, note)
    if not result:
        return ShotsResult(result, False, None, f"the shots could not be fitted together: {result.message}")
    check = check_held_pose(puppet, shot_set, result, options=held, solver_options=options)
    message = f"{len(shot_set)} shots fitted together, RMS {result.rms_px:.2f} px; {check.message}"
    return ShotsResult(result, False, check, message)
