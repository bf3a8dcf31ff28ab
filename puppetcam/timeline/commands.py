"""Undoable edits of a :class:`~puppetcam.timeline.document.Timeline`, as do/undo command objects.

Each command works out, on its first ``do``, the exact keys it removes and adds (a
:class:`~puppetcam.timeline.document.KeyEdit`); ``undo`` applies the inverse and a later ``do`` (redo) the same
edit again, so undo and redo restore the document exactly. A command that cannot apply raises ValueError and
changes nothing. The app wraps each command in a ``QUndoCommand`` on its ``QUndoStack``; :class:`UndoStack` is
the same idea without Qt, for scripts and tests.
"""

from __future__ import annotations

import math

import numpy as np

from .document import KeyEdit, Timeline
from .keyframe import INTERPOLATIONS, Keyframe, keyframe_from_pose


class Command:
    """Base class: subclasses set ``kind`` and ``text`` and implement ``_edit(timeline) -> KeyEdit``."""

    kind = "edit"

    def __init__(self, text):
        self.text = text
        self._done_edit = None

    def _edit(self, timeline: Timeline) -> KeyEdit:
        raise NotImplementedError

    def do(self, timeline: Timeline):
        edit = self._done_edit if self._done_edit is not None else self._edit(timeline)
        timeline.apply(edit, kind=self.kind, text=self.text)
        self._done_edit = edit

    def undo(self, timeline: Timeline):
        if self._done_edit is None:
            raise ValueError(f"cannot undo {self.text!r}: it was never done")
        timeline.apply(self._done_edit.inverse(), kind=self.kind, text=self.text, undo=True)


def _indices(timeline, indices, name="indices"):
    out = sorted(set(int(i) for i in np.atleast_1d(indices)))
    if not out:
        raise ValueError(f"{name} must name at least one key")
    for i in out:
        if not 0 <= i < len(timeline):
            raise ValueError(f"{name}: no key {i}; the timeline has {len(timeline)} keys")
    return out


class InsertKeys(Command):
    """Add one or many keys (a pipeline fills a timeline with one InsertKeys)."""

    kind = "insert"

    def __init__(self, keys):
        keys = (keys,) if isinstance(keys, Keyframe) else tuple(keys)
        if not keys:
            raise ValueError("keys must hold at least one Keyframe")
        super().__init__(f"insert {len(keys)} key{'s' if len(keys) > 1 else ''}" if len(keys) > 1
                         else f"insert key at {keys[0].time_s:.3f} s")
        self.keys = keys

    def _edit(self, timeline):
        return KeyEdit((), self.keys)


class DeleteKeys(Command):
    kind = "delete"

    def __init__(self, indices):
        super().__init__("delete keys")
        self.indices = indices

    def _edit(self, timeline):
        idx = _indices(timeline, self.indices)
        self.text = f"delete {len(idx)} key{'s' if len(idx) > 1 else ''}"
        return KeyEdit(tuple(timeline[i] for i in idx), ())


class MoveKeys(Command):
    """Retime keys: key ``indices[n]`` moves to ``times_s[n]``; poses and everything else stay."""

    kind = "move"

    def __init__(self, indices, times_s):
        super().__init__("move keys")
        self.indices = list(np.atleast_1d(indices))
        self.times_s = [float(t) for t in np.atleast_1d(times_s)]
        if len(self.indices) != len(self.times_s):
            raise ValueError(f"indices and times_s must have the same length, got {len(self.indices)} and "
                             f"{len(self.times_s)}")

    def _edit(self, timeline):
        _indices(timeline, self.indices)
        if len(set(int(i) for i in self.indices)) != len(self.indices):
            raise ValueError("indices must not repeat a key")
        old = tuple(timeline[int(i)] for i in self.indices)
        new = tuple(k.replace(time_s=t) for k, t in zip(old, self.times_s))
        self.text = f"move key to {self.times_s[0]:.3f} s" if len(old) == 1 else f"move {len(old)} keys"
        return KeyEdit(old, new)


class ScaleRange(Command):
    """Stretch (factor > 1) or squeeze (factor < 1) the keys in [start_s, end_s] about ``start_s``; the keys after
    the range shift by the change in its length, so their spacing and order stay."""

    kind = "scale"

    def __init__(self, start_s, end_s, factor):
        if not (math.isfinite(start_s) and math.isfinite(end_s) and end_s >= start_s):
            raise ValueError(f"the range must be finite with end_s >= start_s, got [{start_s}, {end_s}]")
        if not (math.isfinite(factor) and factor > 0):
            raise ValueError(f"factor must be a positive number, got {factor!r}")
        super().__init__(f"scale {start_s:.3f}-{end_s:.3f} s by {factor:g}")
        self.start_s, self.end_s, self.factor = float(start_s), float(end_s), float(factor)

    def _new_time(self, t):
        if t < self.start_s:
            return t
        if t <= self.end_s:
            return self.start_s + (t - self.start_s) * self.factor
        return t + (self.end_s - self.start_s) * (self.factor - 1.0)

    def _edit(self, timeline):
        old = tuple(k for k in timeline.keys if k.time_s >= self.start_s)
        if not any(k.time_s <= self.end_s for k in old):
            raise ValueError(f"no key lies in [{self.start_s}, {self.end_s}] s")
        return KeyEdit(old, tuple(k.replace(time_s=self._new_time(k.time_s)) for k in old))


class ReplaceKey(Command):
    """Replace key ``index`` by ``key`` (the pose of a re-solve, say); a different time moves it too."""

    kind = "replace"

    def __init__(self, index, key: Keyframe):
        if not isinstance(key, Keyframe):
            raise ValueError(f"key must be a Keyframe, got {type(key).__name__}")
        super().__init__(f"replace key at {key.time_s:.3f} s")
        self.index, self.key = int(index), key

    def _edit(self, timeline):
        _indices(timeline, [self.index], "index")
        return KeyEdit((timeline[self.index],), (self.key,))


def checked_replacements(resolved):
    """``resolved`` ({key time in seconds: Keyframe at that time}) as a dict, checked (ValueError naming the time)."""
    resolved = dict(resolved or {})
    for t, key in resolved.items():
        if not isinstance(key, Keyframe) or not math.isclose(key.time_s, t, abs_tol=1e-9):
            raise ValueError(f"resolved[{t!r}] must be a Keyframe at that time")
    return resolved


def replacement_edit(timeline: Timeline, resolved: dict) -> KeyEdit:
    """The KeyEdit putting ``resolved`` (checked by :func:`checked_replacements`) in place of the keys at their
    times; ValueError when a time has no key (the timeline changed since the keys were solved again)."""
    old = []
    for t in sorted(resolved):
        i = timeline.index_at(t)
        if i is None:
            raise ValueError(f"there is no key at {t:.3f} s to replace (the timeline changed since the keys "
                             "were solved again)")
        old.append(timeline[i])
    return KeyEdit(tuple(old), tuple(resolved[t] for t in sorted(resolved)))


class ReplaceKeys(Command):
    """Put keys solved again in place of the keys at their times, in one edit: ``resolved`` is {key time in
    seconds: the new Keyframe at that time} (:func:`puppetcam.pipeline.reshoot.resolve_keys_from_frames`)."""

    kind = "replace"

    def __init__(self, resolved, *, text=None):
        self.resolved = checked_replacements(resolved)
        if not self.resolved:
            raise ValueError("resolved must hold at least one key")
        n = len(self.resolved)
        super().__init__(text or f"re-solve {n} key{'s' if n != 1 else ''}")

    def _edit(self, timeline):
        return replacement_edit(timeline, self.resolved)


class ReplacePose(ReplaceKey):
    """Give key ``index`` a new pose (and optionally a new root placement); its time, mode and sources stay."""

    def __init__(self, index, pose, *, R_world_from_root=None, t_world_from_root=None, rms_px=math.nan,
                 joint_std_deg=None):
        Command.__init__(self, "replace pose")
        self.index = int(index)
        self._args = (pose, R_world_from_root, t_world_from_root, rms_px, joint_std_deg)

    def _edit(self, timeline):
        _indices(timeline, [self.index], "index")
        old = timeline[self.index]
        pose, R, t, rms, std = self._args
        fresh = keyframe_from_pose(old.time_s, pose, R_world_from_root=R, t_world_from_root=t, rms_px=rms,
                                   joint_std_deg=std)
        self.key = old.replace(q_wxyz=fresh.q_wxyz, hinge_rad=fresh.hinge_rad, rms_px=fresh.rms_px,
                               joint_std_deg=fresh.joint_std_deg,
                               root_q_wxyz=old.root_q_wxyz if R is None else fresh.root_q_wxyz,
                               root_t_m=old.root_t_m if t is None else fresh.root_t_m)
        self.text = f"replace pose at {old.time_s:.3f} s"
        return KeyEdit((old,), (self.key,))


class SetInterpolation(Command):
    kind = "interpolation"

    def __init__(self, indices, mode):
        if mode not in INTERPOLATIONS:
            raise ValueError(f"mode must be one of {', '.join(INTERPOLATIONS)}; got {mode!r}")
        super().__init__(f"set interpolation to {mode}")
        self.indices, self.mode = indices, mode

    def _edit(self, timeline):
        old = tuple(timeline[i] for i in _indices(timeline, self.indices))
        return KeyEdit(old, tuple(k.replace(interpolation=self.mode) for k in old))


class UndoStack:
    """A linear undo history (what ``QUndoStack`` does in the app): push does a command, undo/redo walk back and
    forth; pushing after an undo drops the undone commands."""

    def __init__(self, timeline: Timeline, *, limit=1000):
        self.timeline = timeline
        self.limit = int(limit)
        self._done = []
        self._undone = []

    def push(self, command: Command):
        command.do(self.timeline)  # raises (and records nothing) when the command cannot apply
        self._done.append(command)
        self._undone.clear()
        del self._done[:-self.limit]
        return command

    @property
    def can_undo(self):
        return bool(self._done)

    @property
    def can_redo(self):
        return bool(self._undone)

    def undo(self):
        if not self._done:
            raise ValueError("nothing to undo")
        command = self._done.pop()
        command.undo(self.timeline)
        self._undone.append(command)
        return command

    def redo(self):
        if not self._undone:
            raise ValueError("nothing to redo")
        command = self._undone.pop()
        command.do(self.timeline)
        self._done.append(command)
        return command
