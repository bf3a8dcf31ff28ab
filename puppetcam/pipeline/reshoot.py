"""Solving a key again from its shot set: the frames detected afresh (new colours, a changed puppet), then solved.

Each shot's frame is read from where it came from (:class:`~puppetcam.shots.FrameSource`: a video's or image
sequence's frame, a single image file, or the live image kept in the project), detected with the colour profile
given for its camera, and the new shot set solved with :func:`puppetcam.shots.solve_shots`. Every frame is read
before anything is solved, so a missing file stops the re-solve with a message naming the shot and the file, and
the key and its shot set stay as they were: nothing is changed in place, the caller swaps in the new key.
"""

from __future__ import annotations

import os

import cv2
import numpy as np

from ..capture.source import CaptureError
from ..capture.spec import source_from_spec, source_kind
from ..markers.detector import MarkerDetector
from ..markers.profile import default_profile
from ..model.puppet import Puppet
from ..project.document import resolve_path
from ..shots import ShotSet, solve_shots
from ..shots.shotset import check_puppet
from ..timeline import Keyframe, keyframe_from_solve
from .remeasure import reference_shot, resolve_each

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"}


class MissingShotFrame(FileNotFoundError):
    """A shot's source frame cannot be read; ``shot`` (0-based) and ``path`` say which."""

    def __init__(self, shot, path, reason):
        super().__init__(f"shot {shot + 1}: cannot read its frame from {path}: {reason}; the key and its shots "
                         "are unchanged")
        self.shot, self.path, self.reason = shot, path, reason


def read_shot_image(shot, index=0, *, base=None):
    """The BGR image (H, W, 3) uint8 of a shot's source frame. ``base`` resolves relative paths (the project's
    folder). MissingShotFrame when it is gone or unreadable, ValueError when the shot kept no source."""
    if shot.source is None:
        raise ValueError(f"shot {index + 1}: has no source frame kept; it cannot be detected again")
    return read_frame(shot.source, shot.camera_id, index=index, base=base)


def read_frame(src, camera_id="cam0", *, index=0, base=None):
    """The BGR image (H, W, 3) uint8 of a :class:`~puppetcam.shots.FrameSource` (``index``: the shot it is, for
    the message). MissingShotFrame when it is gone or unreadable."""
    if src.live:
        image = cv2.imdecode(np.frombuffer(src.image, np.uint8), cv2.IMREAD_COLOR)
        if image is None:
            raise MissingShotFrame(index, "its kept image", "the image does not decode")
        return image
    if source_kind(src.path) == "device":
        raise MissingShotFrame(index, src.path, "a live camera's frame cannot be read again (keep its image instead)")
    # relative to the project's folder, as its recordings are (never to the current directory)
    path = resolve_path(src.path, base)
    kind = source_kind(os.fspath(path))
    if kind != "images" and not path.exists():
        raise MissingShotFrame(index, path, "no such file")
    if path.suffix.lower() in IMAGE_SUFFIXES and kind != "images":
        image = cv2.imread(os.fspath(path), cv2.IMREAD_COLOR)
        if image is None:
            raise MissingShotFrame(index, path, "not a readable image")
        return image
    try:
        with source_from_spec(os.fspath(path), camera_id=camera_id) as source:
            source.seek(src.frame)
            frame = source.read()
    except (CaptureError, OSError, ValueError) as exc:
        raise MissingShotFrame(index, path, str(exc)) from None
    if frame is None:
        raise MissingShotFrame(index, path, f"it has no frame {src.frame}")
    return np.asarray(frame.image)


def redetect_shots(puppet: Puppet, shot_set: ShotSet, *, profiles=None, base=None) -> ShotSet:
    """The shot set with every shot's points detected again from its source frame.

    profiles : a ColourProfile for every camera, or {camera id: ColourProfile} (missing ids: the puppet's
        default colours); None: the default colours
    """
    check_puppet(shot_set, puppet)
    images = [read_shot_image(s, n, base=base) for n, s in enumerate(shot_set)]  # all read before any change
    detectors = {}
    shots = []
    for n, (s, image) in enumerate(zip(shot_set, images)):
        if image.shape[:2] != (s.intrinsics.height, s.intrinsics.width):
            raise ValueError(f"shot {n + 1}: its frame is {image.shape[1]}x{image.shape[0]} but the shot's camera "
                             f"{s.camera_id!r} is {s.intrinsics.width}x{s.intrinsics.height}")
        profile = profiles.get(s.camera_id) if isinstance(profiles, dict) else profiles
        key = id(profile)
        if key not in detectors:
            detectors[key] = MarkerDetector(profile or default_profile(puppet), puppet.marker_names)
        shots.append(s.replace(points_px=detectors[key].detect(image).points_px))
    return ShotSet(tuple(shots))


def resolve_shots(puppet: Puppet, shot_set: ShotSet, *, profiles=None, base=None, options=None,
                  held=None) -> tuple:
    """Detect a shot set again and solve it: (new ShotSet, ShotsResult)."""
    fresh = redetect_shots(puppet, shot_set, profiles=profiles, base=base)
    return fresh, solve_shots(puppet, fresh, options=options, held=held)


def resolve_key(puppet: Puppet, key: Keyframe, *, profiles=None, base=None, options=None, held=None,
                reference_shot=0, R_world_from_cam=None, t_world_from_cam=None) -> tuple:
    """A key solved again from its shot set: (new Keyframe, ShotsResult). The new key keeps the time,
    interpolation and review note, takes the new pose, the root placed through ``reference_shot``'s view (in the
    world frame ``R_world_from_cam``, ``t_world_from_cam`` of that shot's camera, as
    :func:`~puppetcam.timeline.root_placement_from_view`; the project's ``world``), and the re-detected shot set. ValueError when the key has no shot set or
    the new fit failed (the message says why); MissingShotFrame when a frame is gone."""
    if key.shots is None:
        raise ValueError(f"the key at {key.time_s:.3f} s has no shot set to solve again from")
    fresh, out = resolve_shots(puppet, key.shots, profiles=profiles, base=base, options=options, held=held)
    if not out:
        raise ValueError(f"the key at {key.time_s:.3f} s could not be solved again: {out.message}")
    new = keyframe_from_solve(key.time_s, out.result, reference_camera=reference_shot,
                              R_world_from_cam=R_world_from_cam, t_world_from_cam=t_world_from_cam,
                              interpolation=key.interpolation, source_frames=key.source_frames)
    return new.replace(review=key.review, shots=fresh), out


def resolve_keys_from_frames(puppet: Puppet, keys, world, *, profiles=None, base=None, progress=None):
    """Solve every key of ``keys`` (a snapshot of a timeline's keys: this may run in another thread) that has a
    shot set again from its frames, detected afresh with ``profiles`` (a ColourProfile for every camera, or
    {camera id: ColourProfile}; None: the puppet's colours): what new colours change. ``world`` is the project's
    WorldFrame (the root is placed through the shot of its reference camera, else the first shot); ``base``
    resolves relative frame paths (the project's folder). ``progress(done, total)`` after each key.

    Returns a :class:`puppetcam.pipeline.remeasure.Resolved`: the keys solved again by time, the times of keys
    with no shot set (kept), and per key that could not be solved again (a frame gone, a fit that failed) its
    time and why; those keys stay as they were. Nothing is changed here:
    :class:`puppetcam.timeline.ReplaceKeys` puts the new keys in, undoably.
    """
    def solve(key):
        new, _ = resolve_key(puppet, key, profiles=profiles, base=base, reference_shot=reference_shot(key.shots, world),
                             R_world_from_cam=world.R_world_from_cam, t_world_from_cam=world.t_world_from_cam)
        return new

    return resolve_each(keys, solve, progress=progress)
