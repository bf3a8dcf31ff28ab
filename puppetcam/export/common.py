"""What the animation exporters share: the scale to a character height and sampling the timeline."""

from __future__ import annotations

import math

from ..model.puppet import Puppet
from ..timeline import Samples, Timeline

DEFAULT_FPS = 30.0


def export_scale(puppet: Puppet, height_m=None):
    """Length scale of an export: 1 (the puppet's own metres) or ``height_m / puppet.height_m``, so that a 30 cm
    puppet drives a character ``height_m`` tall (``height_m=1.75``: a human-sized character)."""
    if height_m is None:
        return 1.0
    if isinstance(height_m, bool) or not isinstance(height_m, (int, float)) or not math.isfinite(height_m) \
            or height_m <= 0:
        raise ValueError(f"height_m must be a positive number of metres, got {height_m!r}")
    return float(height_m) / puppet.height_m


def sample_for_export(timeline: Timeline, fps) -> Samples:
    """The timeline sampled at ``fps`` from its first key to its last; ValueError when it has no keys."""
    if len(timeline) == 0:
        raise ValueError("the timeline has no keys: nothing to export")
    return timeline.sample(fps)
