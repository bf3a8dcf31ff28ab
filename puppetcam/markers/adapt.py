"""Slow adaptation of a camera's marker hues to what tracking confirms (auto white balance drifting in a take).

A webcam's white balance moves a marker's hue by several degrees over a session, more for the mixed hues (a
hue between two primaries moves with the ratio of two channels). :class:`HueAdapter` keeps each colour's hue
as an exponential average of the hues of the markers the solver confirmed (detected where the fitted pose puts
them), so the detector's windows follow the drift. Bounds keep it from wandering: a hue stays within
``max_shift_deg`` of the learned one and never comes closer to another colour's current hue than
``min_gap_fraction`` of their learned gap, so it cannot walk onto a neighbour's hue.
"""

from __future__ import annotations


import numpy as np

from .profile import ColourProfile, hue_distance


def _signed(a, b):
    """a - b on the hue circle, in (-180, 180]."""
    return (np.asarray(a, float) - np.asarray(b, float) + 180.0) % 360.0 - 180.0


class HueAdapter:
    """profile : the learned profile (the anchor). rate : weight of one frame's confirmed hue (0..1).
    max_shift_deg : how far a hue may move from the learned one. min_gap_fraction : of the learned gap to each
    other colour, the part that must stay between them. rebuild_deg : a new profile is made once a hue has moved
    this far since the last one."""

    def __init__(self, profile: ColourProfile, *, rate=0.4, max_shift_deg=20.0, min_gap_fraction=0.5,
                 rebuild_deg=1.5):
        if not isinstance(profile, ColourProfile):
            raise ValueError(f"profile must be a ColourProfile, got {type(profile).__name__}")
        if not 0.0 < rate <= 1.0 or not max_shift_deg >= 0 or not 0.0 <= min_gap_fraction < 1.0:
            raise ValueError(f"rate must be in (0, 1], max_shift_deg >= 0 and min_gap_fraction in [0, 1), got "
                             f"{rate}, {max_shift_deg}, {min_gap_fraction}")
        self.base = profile
        self.rate = float(rate)
        self.max_shift_deg = float(max_shift_deg)
        self.rebuild_deg = float(rebuild_deg)
        self.learned = np.array([c.hue_deg for c in profile.colours])
        self.hues = self.learned.copy()
        self._built = self.learned.copy()
        gaps = hue_distance(self.learned[:, None], self.learned[None, :])
        np.fill_diagonal(gaps, np.inf)
        self._min_gap = min_gap_fraction * gaps  # (K, K)
        self.profile = profile

    @property
    def shift_deg(self):
        """(K,) how far each hue has moved from the learned one, signed degrees."""
        return _signed(self.hues, self.learned)

    def update(self, colours, hues_deg):
        """Take one frame's confirmed markers: ``colours`` (n,) colour indices and their measured ``hues_deg``
        (n,). Returns the adapted :class:`ColourProfile` when it changed enough to rebuild a detector, else
        None (``self.profile`` is always the current one)."""
        colours = np.asarray(colours, int)
        hues = np.asarray(hues_deg, float)
        ok = np.isfinite(hues)
        colours, a = colours[ok], np.radians(hues[ok])
        if not colours.size:
            return None
        n = len(self.hues)
        seen = np.degrees(np.arctan2(np.bincount(colours, np.sin(a), n), np.bincount(colours, np.cos(a), n)))
        k = np.unique(colours)
        step = self.rate * _signed(seen[k], self.hues[k])
        new = self.learned[k] + np.clip(_signed(self.hues[k] + step, self.learned[k]), -self.max_shift_deg,
                                        self.max_shift_deg)
        # never closer to another colour's current hue than its share of their learned gap
        d = np.abs(_signed(new[:, None], self.hues[None, :]))
        d[np.arange(len(k)), k] = np.inf
        ok = np.all(d >= self._min_gap[k], axis=1)
        self.hues[k[ok]] = new[ok] % 360.0
        if np.max(np.abs(_signed(self.hues, self._built))) < self.rebuild_deg:
            return None
        self._built = self.hues.copy()
        self.profile = self.base.with_hues(self.hues)
        return self.profile
