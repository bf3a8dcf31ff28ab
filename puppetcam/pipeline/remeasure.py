"""Keys solved again with a measured puppet and cameras (the puppet measured from itself, docs/selfcal.md).

A key keeps its observations only when it was made from a shot set (``Keyframe.shots``: every shot's marker
pixels and its camera): such a key is solved again from those points, with the measured puppet and each shot's
camera given its measured intrinsics (by camera id; a camera not measured keeps its own). A key of one live
frame-set kept no points (only its frame's index), so it stays as it is and is counted as such. Nothing is
changed here: the caller puts the keys in with :class:`puppetcam.project.measurement.UseMeasurement`, undoably.

The pose solver models markers off the joint centres (puppet format 2), so a key is simply solved again from
its shots (:func:`puppetcam.shots.solve_shots`) and kept when it passes the solver's fit check.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..model.puppet import Puppet
from ..shots import ShotSet, solve_shots
from ..timeline import Timeline, keyframe_from_solve



@dataclass(frozen=True)
class Resolved:
    """resolved : {key time (s): new Keyframe}; kept : times of keys with no kept points (unchanged);
    failed : (time, reason) of keys whose new fit failed (unchanged)."""

    resolved: dict
    kept: tuple
    failed: tuple

    def summary(self):
        parts = [f"{len(self.resolved)} key(s) re-solved"]
        if self.kept:
            parts.append(f"{len(self.kept)} kept as they were (made from one live frame: no points kept to solve "
                         "again from)")
        if self.failed:
            parts.append(f"{len(self.failed)} could not be solved again (kept): "
                         + "; ".join(f"{t:.2f} s: {why}" for t, why in self.failed[:3]))
        return ", ".join(parts)


def remeasured_shots(shot_set: ShotSet, intrinsics_by_id: dict) -> ShotSet:
    """``shot_set`` with each shot's intrinsics replaced by its camera's measured ones (same image size only)."""
    shots = []
    for s in shot_set:
        new = intrinsics_by_id.get(s.camera_id)
        if new is not None and (new.width, new.height) == (s.intrinsics.width, s.intrinsics.height):
            s = s.replace(intrinsics=new)
        shots.append(s)
    return ShotSet(tuple(shots))


def resolve_keys(puppet: Puppet, timeline, intrinsics_by_id: dict, world, *, progress=None) -> Resolved:
    """Solve every key of ``timeline`` (a Timeline, or its keys: a snapshot taken where the timeline is edited,
    when this runs in another thread) that has a shot set again with ``puppet`` and ``intrinsics_by_id``
    ({camera id: Intrinsics}); ``world`` is the project's WorldFrame (the key's root is placed through the shot
    of its reference camera, else the first shot). ``progress(done, total)`` after each key."""
    def solve(key):
        shots = remeasured_shots(key.shots, intrinsics_by_id)
        return _solved_key(puppet, key, shots, world, reference_shot(shots, world)).replace(review=key.review,
                                                                                            shots=shots)

    keys = timeline.keys if isinstance(timeline, Timeline) else tuple(timeline)
    return resolve_each(keys, solve, progress=progress)


def reference_shot(shots: ShotSet, world) -> int:
    """The shot a key's root is placed through: the first of the world's reference camera, else the first."""
    ids = shots.camera_ids
    return ids.index(world.reference_camera) if world.reference_camera in ids else 0


def resolve_each(keys, solve, *, progress=None) -> Resolved:
    """``solve(key)`` -> the new Keyframe, for every key of ``keys`` that has a shot set; a key whose solve
    raises ValueError (its fit failed) or FileNotFoundError (a frame gone) stays, with the reason.
    ``progress(done, total)`` after each key."""
    resolved, kept, failed = {}, [], []
    keys = tuple(keys)
    for n, key in enumerate(keys):
        if key.shots is None:
            kept.append(key.time_s)
        else:
            try:
                resolved[key.time_s] = solve(key)
            except (ValueError, FileNotFoundError) as exc:
                failed.append((key.time_s, str(exc)))
        if progress is not None:
            progress(n + 1, len(keys))
    return Resolved(resolved, tuple(kept), tuple(failed))


def _solved_key(puppet, key, shots, world, ref):
    out = solve_shots(puppet, shots)
    if not out:
        raise ValueError(out.message)
    if out.result.views[ref] is None:
        ref = next(s for s, v in enumerate(out.result.views) if v is not None)
    return keyframe_from_solve(key.time_s, out.result, reference_camera=ref, R_world_from_cam=world.R_world_from_cam,
                               t_world_from_cam=world.t_world_from_cam, interpolation=key.interpolation,
                               source_frames=key.source_frames)
