"""Real human motion for synthetic takes: the DeepMimic clips bundled with puppetcam (walk, kick, punch),
retargeted onto a puppet. Only the bundled clips are used, so a scenario renders the same everywhere."""

from __future__ import annotations

from ..model.puppet import Puppet
from .deepmimic import bundled_deepmimic_clips, load_deepmimic, retarget_deepmimic

_CACHE = {}


def real_clips(puppet: Puppet, fps: float):
    """Every bundled real-motion clip retargeted onto ``puppet`` at ``fps``: tuple of PuppetMotion."""
    key = (id(puppet), float(fps))
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is puppet:
        return hit[1]
    clips = tuple(retarget_deepmimic(puppet, load_deepmimic(path), fps=fps) for path in bundled_deepmimic_clips())
    if len(_CACHE) > 8:
        _CACHE.clear()
    _CACHE[key] = (puppet, clips)
    return clips
