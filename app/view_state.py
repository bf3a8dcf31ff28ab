"""What the animator is looking at, apart from the project: the playhead, the selected keys, looping playback and
the alternative pose picked among a one-camera fit's hypotheses.

A plain evented object (no Qt, :class:`puppetcam.events.Observable` like the project and its timeline): the
timeline widget draws it and changes it through its setters, the window observes it (the 3D view follows the
playhead), so a script or a test can move the playhead or select keys without touching a widget.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from puppetcam.events import Observable
from puppetcam.shots import ShotSet


@dataclass(frozen=True)
class ViewChange:
    """``attribute`` ("playhead", "selected", "loop", "hypothesis", "limbs" or "shots") changed from ``old`` to ``new``."""

    attribute: str
    old: object
    new: object


class ViewState(Observable):
    """playhead : seconds, >= 0; selected : frozenset of key times (stable across edits, unlike indices);
    loop : whether playback starts over at the last key; hypothesis : index of the picked alternative pose of a
    one-camera fit, 0 the best (what Capture keys; the alternatives view resets it to 0 when fewer are shown);
    limbs : the live pose's per-limb depth configuration, one code per limb (see
    :class:`puppetcam.solve.flips.LimbFlipper`), () when there is none: the window sets it from each new fit and
    when a limb is clicked; set by a script, it flips the live pose to it; Capture keys that configuration;
    shots : the shot set being taken (:class:`puppetcam.shots.ShotSet`, several frames of one held pose), None
    when not in shot mode: the shots strip draws it and removes shots, the window adds shots, keys them and
    clears them."""

    def __init__(self, *, playhead=0.0, selected=(), loop=True, hypothesis=0, limbs=(), shots=None):
        super().__init__()
        self._playhead, self._selected, self._loop, self._hypothesis, self._limbs = 0.0, frozenset(), True, 0, ()
        self._shots = None
        self.playhead, self.selected, self.loop, self.hypothesis, self.limbs = playhead, selected, loop, hypothesis, limbs
        self.shots = shots

    def _set(self, attribute, value):
        old = getattr(self, "_" + attribute)
        if old != value:
            setattr(self, "_" + attribute, value)
            self._emit(ViewChange(attribute, old, value))

    @property
    def playhead(self):
        return self._playhead

    @playhead.setter
    def playhead(self, t):
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or t < 0:
            raise ValueError(f"playhead must be a finite time >= 0 s, got {t!r}")
        self._set("playhead", float(t))

    @property
    def selected(self):
        return self._selected

    @selected.setter
    def selected(self, times):
        times = frozenset(float(t) for t in times)
        if not all(math.isfinite(t) for t in times):
            raise ValueError(f"selected must be finite key times, got {sorted(times)}")
        self._set("selected", times)

    @property
    def loop(self):
        return self._loop

    @loop.setter
    def loop(self, on):
        self._set("loop", bool(on))

    @property
    def hypothesis(self):
        return self._hypothesis

    @hypothesis.setter
    def hypothesis(self, k):
        if isinstance(k, bool) or not isinstance(k, int) or k < 0:
            raise ValueError(f"hypothesis must be an index >= 0, got {k!r}")
        self._set("hypothesis", int(k))

    @property
    def limbs(self):
        return self._limbs

    @limbs.setter
    def limbs(self, codes):
        codes = tuple(codes)
        if not all(isinstance(c, int) and not isinstance(c, bool) and c >= 0 for c in codes):
            raise ValueError(f"limbs must be one code >= 0 per limb, got {codes!r}")
        self._set("limbs", codes)

    @property
    def shots(self):
        return self._shots

    @shots.setter
    def shots(self, shot_set):
        if shot_set is not None and not isinstance(shot_set, ShotSet):
            raise ValueError(f"shots must be a ShotSet or None, got {type(shot_set).__name__}")
        if shot_set is not self._shots:  # a new set is a new value even when equal (a shot removed and taken again)
            old, self._shots = self._shots, shot_set
            self._emit(ViewChange("shots", old, shot_set))
