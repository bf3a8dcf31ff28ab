"""Turning a fit into a key the way the app captures one: which result to key (the chosen hypothesis with one camera), the command."""

from __future__ import annotations

from ..solve.flips import LimbFlipper
from ..timeline import InsertKeys, ReplaceKey, keyframe_from_solve

from .review import review_note


def chosen_result(fit, hypothesis=0, *, limbs=(), puppet=None, cameras=None):
    """The SolveResult to key: hypothesis ``hypothesis`` when the solver offered alternatives, else the fit's;
    with ``limbs`` (one code per limb, :class:`puppetcam.solve.flips.LimbFlipper`; ``puppet`` and the fit's
    ``cameras`` needed then), that pose with its limbs set to those configurations (unchanged when it has them)."""
    r = fit.result
    if r is not None and len(r.hypotheses) > 1 and 0 <= hypothesis < len(r.hypotheses):
        r = r.hypotheses[hypothesis]
    if limbs and r is not None and r.pose is not None and all(v is not None for v in r.views):
        if puppet is None or cameras is None:
            raise ValueError("limbs needs the puppet and the fit's cameras")
        flipper = LimbFlipper(puppet, fit.points_px, cameras)
        if tuple(limbs) != flipper.codes(r):
            r = flipper.configure(r, tuple(limbs))
    return r


def key_from_fit(fit, time_s, world, camera_ids, *, hypothesis=0, interpolation="smooth", verdict=None, limbs=(),
                 puppet=None, cameras=None):
    """A Keyframe at ``time_s`` from a FrameFit, placed in the project's world frame (its reference camera, or
    the first camera that has a view); a doubtful ``verdict`` (the fit check's) becomes the key's review note;
    ``limbs``, ``puppet``, ``cameras``: the per-limb configuration to key (see :func:`chosen_result`)."""
    result = chosen_result(fit, hypothesis, limbs=limbs, puppet=puppet, cameras=cameras)
    ref = camera_ids.index(world.reference_camera) if world.reference_camera in camera_ids else 0
    if result.views[ref] is None:
        ref = next(c for c, v in enumerate(result.views) if v is not None)
    key = keyframe_from_solve(time_s, result, reference_camera=ref, R_world_from_cam=world.R_world_from_cam,
                              t_world_from_cam=world.t_world_from_cam, interpolation=interpolation,
                              source_frames=(int(fit.index),))
    note = review_note(verdict)
    return key.replace(review=note) if note else key


def capture_command(timeline, key):
    """InsertKeys, or ReplaceKey when a key already sits at the key's time (keeping its interpolation)."""
    i = timeline.index_at(key.time_s)
    if i is None:
        return InsertKeys(key)
    return ReplaceKey(i, key.replace(time_s=timeline[i].time_s, interpolation=timeline[i].interpolation))
