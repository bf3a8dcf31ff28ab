"""Turn what the user typed (``0``, ``/dev/video2``, ``take1.avi``, ``shots/``, ``shots/frame_%04d.png``) into a
frame source."""

from __future__ import annotations

import os
from pathlib import Path

from .device import DeviceSource
from .images import DEFAULT_SEQUENCE_FPS, ImageSequenceSource, is_sequence_pattern
from .video import VideoFileSource


def source_kind(spec):
    """``"device"``, ``"images"`` or ``"video"`` for a source spec (see :func:`source_from_spec`)."""
    if isinstance(spec, int) and not isinstance(spec, bool):
        return "device"
    text = os.fspath(spec) if isinstance(spec, os.PathLike) else spec
    if not isinstance(text, str) or not text:
        raise ValueError(f"source must be a camera index, a device path, a video file or an image folder, got {spec!r}")
    if text.isdigit() or text.startswith("/dev/"):
        return "device"
    if is_sequence_pattern(text) or Path(text).is_dir():
        return "images"
    return "video"


def source_from_spec(spec, *, camera_id="cam0", width=None, height=None, fps=None, fourcc="MJPG",
                     exposure=None, white_balance_k=None, sequence_fps=DEFAULT_SEQUENCE_FPS):
    """A closed :class:`FrameSource` for ``spec``:

    - a camera index (``0`` or ``"0"``) or a device path (``"/dev/video2"``): :class:`DeviceSource` with the
      requested ``width``, ``height``, ``fps``, ``fourcc``, ``exposure`` and ``white_balance_k``;
    - a folder, or a file pattern with a ``%d``/``%04d`` field: :class:`ImageSequenceSource` at ``sequence_fps``;
    - anything else: a video file, :class:`VideoFileSource`.

    Nothing is opened here: the source reports a missing file or device when it is opened.
    """
    kind = source_kind(spec)
    if kind == "device":
        device = int(spec) if isinstance(spec, int) or str(spec).isdigit() else os.fspath(spec)
        return DeviceSource(device, camera_id=camera_id, width=width, height=height, fps=fps, fourcc=fourcc,
                            exposure=exposure, white_balance_k=white_balance_k)
    if kind == "images":
        return ImageSequenceSource(os.fspath(spec), camera_id=camera_id, fps=sequence_fps)
    return VideoFileSource(os.fspath(spec), camera_id=camera_id)
