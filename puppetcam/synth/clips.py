"""Real human motion for synthetic takes: the motion-capture clips at hand, retargeted onto a puppet."""

from __future__ import annotations

import logging

from ..model.puppet import Puppet
from .bvh_motion import load_bvh
from .retarget import retarget_bvh
from .samples import DEFAULT_BVH

log = logging.getLogger(__name__)


_CACHE = {}


def _clips(puppet: Puppet, fps: float):
    key = (id(puppet), fps)
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is puppet:
        return hit[1]
    clips = []
    try:
        from . import deepmimic
    except ImportError:  # not built yet in this checkout
        deepmimic = None
    if deepmimic is not None:
        for path in deepmimic.bundled_clips():
            clips.append(deepmimic.retarget_deepmimic(puppet, deepmimic.load_deepmimic(path), fps=fps))
    if DEFAULT_BVH.is_file():
        clips.append(retarget_bvh(puppet, load_bvh(DEFAULT_BVH), fps=fps))
    if not clips:
        raise FileNotFoundError(f"no motion clips found (looked for the bundled DeepMimic clips and {DEFAULT_BVH})")
    if len(_CACHE) > 8:
        _CACHE.clear()
    _CACHE[key] = (puppet, tuple(clips))
    return _CACHE[key][1]


def real_clips(puppet: Puppet, fps: float):
    """Every available real-motion clip retargeted onto ``puppet`` at ``fps``: tuple of PuppetMotion."""
    return _clips(puppet, float(fps))
