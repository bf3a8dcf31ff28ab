"""Turning a fit into a key the way the app captures one: which result to key (the chosen hypothesis with one camera), the command."""

from __future__ import annotations

from ..timeline import InsertKeys, ReplaceKey, keyframe_from_solve

from .review import review_note


def chosen_result(fit, hypothesis=0):
    """The SolveResult to key: hypothesis ``hypothesis`` when the solver offered alternatives, else the fit's."""
    r = fit.result
    if r is not None and len(r.hypotheses) > 1 and 0 <= hypothesis < len(r.hypotheses):
        return r.hypotheses[hypothesis]
    return r


def key_from_fit(fit, time_s, world, camera_ids, *, hypothesis=0, interpolation="smooth", verdict=None):
    """A Keyframe at ``time_s`` from a FrameFit, placed in the project's world frame (its reference camera, or
    the first camera that has a view); a doubtful ``verdict`` (the fit check's) becomes the key's review note."""
    result = chosen_result(fit, hypothesis)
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
