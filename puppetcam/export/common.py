"""What the animation exporters share: the bounds on their options, the scale to a character height, sampling the
timeline, and the refusal of values a file cannot hold.

The bounds keep an export to what an animation can need and a disk can take:

* ``fps`` in [:data:`MIN_FPS`, :data:`MAX_FPS`]: the same ceiling as a project's frame rate
  (:data:`puppetcam.project.document.MAX_FPS`), no camera films faster; below one frame a second is no animation,
  and a BVH's frame time of ``1 / fps`` would run to hundreds of digits.
* ``height_m`` in [:data:`MIN_HEIGHT_M`, :data:`MAX_HEIGHT_M`] metres (a millimetre to a kilometre): every length
  written is multiplied by ``height_m / puppet.height_m``, and 1e308 made the BVH's offsets infinite.
* at most :data:`MAX_EXPORT_FRAMES` frames (the timeline's length times ``fps``, plus one): 200,000 frames are 1.9
  hours at 30 fps or 3.3 minutes at 1000 fps, about 100 MB of BVH or 330 MB of JSON for the bundled puppet, and
  the exporters hold about 4 KB per frame while they work (0.8 GB). ``--fps 1e7`` grew a file to 9.1 GB before.

Each check raises ValueError naming the option (``name``: ``"fps"`` for the API, ``"--fps"`` on the command line).
"""

from __future__ import annotations

import math

import numpy as np

from ..model.puppet import Puppet
from ..timeline import Samples, Timeline

DEFAULT_FPS = 30.0
MIN_FPS = 1.0
MAX_FPS = 1000.0
MIN_HEIGHT_M = 1e-3
MAX_HEIGHT_M = 1e3
MAX_EXPORT_FRAMES = 200_000


def _number(value, name):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    return float(value)


def check_fps(fps, *, name="fps"):
    """``fps`` as a float in [MIN_FPS, MAX_FPS], or ValueError naming ``name``."""
    value = _number(fps, name)
    if not MIN_FPS <= value <= MAX_FPS:  # (NaN fails too)
        raise ValueError(f"{name} must be between {MIN_FPS:g} and {MAX_FPS:g} frames per second, got {fps!r}")
    return value


def check_height_m(height_m, *, name="height_m"):
    """``height_m`` as a float in [MIN_HEIGHT_M, MAX_HEIGHT_M] metres, None for None (the puppet's own size)."""
    if height_m is None:
        return None
    value = _number(height_m, name)
    if not MIN_HEIGHT_M <= value <= MAX_HEIGHT_M:
        raise ValueError(f"{name} must be a character height between {MIN_HEIGHT_M:g} and {MAX_HEIGHT_M:g} metres, "
                         f"got {height_m!r}")
    return value


def export_scale(puppet: Puppet, height_m=None):
    """Length scale of an export: 1 (the puppet's own metres) or ``height_m / puppet.height_m``, so that a 30 cm
    puppet drives a character ``height_m`` tall (``height_m=1.75``: a human-sized character)."""
    height = check_height_m(height_m)
    if height is None:
        return 1.0
    scale = height / puppet.height_m
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f"height_m {height_m!r} over the puppet's height {puppet.height_m!r} m is no usable scale")
    return scale


def bytes_per_frame(puppet: Puppet, kind):
    """A rough size of one exported frame in bytes (for messages): about 10 characters per BVH channel, 20 per
    number in JSON or CSV, 4 bytes per float in glTF (a third more in base64)."""
    n = len(puppet.joints)
    dofs = sum(3 if j.dof == "ball" else 1 if j.dof == "hinge" else 0 for j in puppet.joints)
    if kind == "bvh":
        return 10 * (6 + 3 * (n - 1))
    if kind in ("json", "csv"):
        return 20 * (dofs + 3 * n + 9) + (0 if kind == "csv" else 8 * n)
    per = 4 * (1 + 4 * n + 3)
    return per * 4 // 3 if kind == "gltf" else per


FORMAT_NAMES = {"bvh": "BVH", "json": "JSON", "csv": "CSV", "gltf": "glTF", "glb": "glTF"}


def _size(n_bytes):
    for unit, size in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n_bytes >= size:
            return f"{n_bytes / size:.3g} {unit}"
    return f"{n_bytes:.0f} bytes"


def export_frames(timeline: Timeline, fps):
    """How many frames sampling ``timeline`` at ``fps`` from its first key to its last gives (without sampling)."""
    return int(math.floor(timeline.duration_s * fps + 1e-6)) + 1


def check_frames(timeline: Timeline, fps, *, kind="bvh", frames=None):
    """ValueError, saying how many frames and bytes it would need and what to change, when exporting ``timeline``
    at ``fps`` would write more than :data:`MAX_EXPORT_FRAMES` frames. ``frames``: the count when it is not the
    regular grid (glTF adds a sample at each key)."""
    n = export_frames(timeline, fps) if frames is None else int(frames)
    if n > MAX_EXPORT_FRAMES:
        duration = timeline.duration_s
        best = math.floor((MAX_EXPORT_FRAMES - 1) / duration) if duration > 0 else 0
        hint = f"lower the fps to at most {best:,}, or" if best >= MIN_FPS else "at any fps, so"
        first, last = timeline.times[[0, -1]]
        size = _size(n * bytes_per_frame(timeline.puppet, kind))
        raise ValueError(
            f"exporting {duration:.6g} s of animation at {fps:g} fps would write {n:,} frames (about {size} of "
            f"{FORMAT_NAMES.get(kind, kind)}); an export holds at most {MAX_EXPORT_FRAMES:,} frames: {hint} remove "
            f"keys far from the others (the keys run from {first:.6g} s to {last:.6g} s)")
    return n


def check_export(timeline: Timeline, *, fps, height_m, kind):
    """The checks an exporter makes before any work: keys to export, ``fps`` and ``height_m`` in range, the frame
    count bounded. Returns (fps, scale)."""
    if len(timeline) == 0:
        raise ValueError("the timeline has no keys: nothing to export")
    fps = check_fps(fps)
    scale = export_scale(timeline.puppet, height_m)
    check_frames(timeline, fps, kind=kind)
    return fps, scale


def sample_for_export(timeline: Timeline, fps) -> Samples:
    """The timeline sampled at ``fps`` from its first key to its last; ValueError when it has no keys, when ``fps``
    is out of range or when there would be too many frames."""
    if len(timeline) == 0:
        raise ValueError("the timeline has no keys: nothing to export")
    fps = check_fps(fps)
    check_frames(timeline, fps)
    return timeline.sample(fps)


def check_finite(values, *, what, times_s, columns):
    """ValueError naming the column, the time and the value when ``values`` (F, C) holds a NaN or an infinity
    (``columns``: C names, ``times_s``: (F,)). Called on what a file would hold, before anything is written."""
    values = np.asarray(values)
    bad = ~np.isfinite(values)
    if bad.any():
        f, c = np.argwhere(bad)[0]
        count = int(bad.sum())
        raise ValueError(f"{what}: {columns[c]} at {float(times_s[f]):.6g} s is {float(values[f, c])!r}, which the "
                         f"file cannot hold ({count:,} value{'s' if count > 1 else ''} not finite); nothing was "
                         f"written")
