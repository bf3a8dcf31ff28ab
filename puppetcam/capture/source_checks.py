"""Quick checks of a choice of sources before the capture is restarted with it (no Qt): the files exist and
open, a session folder has its manifest, calibration files load and fit the videos' image size. Each raises
ValueError naming the file."""

from __future__ import annotations

from pathlib import Path

from ..calibration.yaml_io import load_intrinsics
from .session import load_session
from .spec import source_from_spec


def _naming(path, exc):
    text = str(exc)
    return text if str(path) in text else f"{path}: {text}"


def check_session(path):
    """``path`` (a str) if it is a recorded session folder."""
    if not path:
        raise ValueError("Choose a session folder, or one of the bundled samples.")
    if not Path(path).is_dir():
        raise ValueError(f"{path}: no such folder")
    try:
        load_session(path)
    except (ValueError, OSError) as exc:
        raise ValueError(_naming(path, exc)) from None
    return str(path)


def check_videos(paths):
    """The (width, height) of each video file (or image folder) in ``paths``, opening each briefly."""
    sizes = []
    for path in paths:
        if not Path(path).exists():
            raise ValueError(f"{path}: no such file")
        try:
            with source_from_spec(str(path)) as source:
                sizes.append((source.properties.width, source.properties.height))
        except (ValueError, OSError) as exc:
            raise ValueError(_naming(path, exc)) from None
    return sizes


def check_calibrations(paths, sizes=None):
    """Each intrinsics YAML in ``paths`` (None: none for that camera) loads and, where ``sizes`` gives the
    camera's (width, height), is for that image size."""
    for c, path in enumerate(paths):
        if path is None:
            continue
        try:
            intrinsics = load_intrinsics(path)
        except (ValueError, OSError) as exc:
            raise ValueError(_naming(path, exc)) from None
        if sizes is not None and (intrinsics.width, intrinsics.height) != tuple(sizes[c]):
            raise ValueError(f"{path} is for {intrinsics.width}x{intrinsics.height} images, camera cam{c} gives "
                             f"{sizes[c][0]}x{sizes[c][1]}")
