"""Which cameras are there: the V4L2 device nodes on Linux (without opening them), camera indices elsewhere."""

from __future__ import annotations

import logging
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path

logger = logging.getLogger(__name__)

SYSFS_V4L2 = "/sys/class/video4linux"
_NODE = re.compile(r"video(\d+)")


@dataclass(frozen=True)
class CameraInfo:
    """One camera found by :func:`list_cameras`.

    device : what :class:`DeviceSource` takes (the index N of ``/dev/videoN`` on Linux, else the OpenCV index).
    path : ``/dev/videoN`` on Linux, ``"camera N"`` elsewhere. name : the driver's name ("" when unknown).
    node_index : on Linux the node's index among its camera's nodes (sysfs ``index``): 0 is the picture,
        1 and up are usually metadata nodes that cannot be opened as a camera; None when unknown.
    """

    device: int
    path: str
    name: str = ""
    node_index: int | None = None

    @property
    def label(self):
        text = f"{self.path} ({self.name})" if self.name else self.path
        if self.node_index:
            text += " - metadata node?"
        return text


def _read_text(path):
    try:
        return Path(path).read_text(encoding="utf-8", errors="replace").strip()
    except OSError:
        return None


def _v4l2_nodes(dev_dir, sysfs_dir):
    try:
        names = os.listdir(dev_dir)
    except OSError as exc:
        logger.warning("cannot list %s: %s", dev_dir, exc)
        return ()
    found = []
    for entry in names:
        match = _NODE.fullmatch(entry)
        if match is None:
            continue
        n = int(match.group(1))
        name = _read_text(Path(sysfs_dir) / entry / "name") or ""
        index = _read_text(Path(sysfs_dir) / entry / "index")
        found.append(CameraInfo(n, f"/dev/{entry}", name, int(index) if index and index.isdigit() else None))
    return tuple(sorted(found, key=lambda c: c.device))


def _opencv_indices(open_capture, max_index):
    if open_capture is None:
        import cv2
        open_capture = cv2.VideoCapture
    found = []
    for n in range(max_index):
        cap = open_capture(n)
        try:
            opened = cap.isOpened()
        finally:
            cap.release()
        if not opened:
            break  # indices are consecutive; trying past a gap costs seconds on some backends
        found.append(CameraInfo(n, f"camera {n}"))
    return tuple(found)


def list_cameras(*, linux=None, dev_dir="/dev", sysfs_dir=SYSFS_V4L2, open_capture=None, max_index=8):
    """The cameras there are, as a tuple of :class:`CameraInfo` in device order.

    On Linux (``linux`` None: this machine's platform) the ``videoN`` nodes in ``dev_dir`` with their V4L2
    names from ``sysfs_dir``; nothing is opened, so it is quick even when a camera is busy. Elsewhere OpenCV
    indices 0, 1, ... are opened with ``open_capture(index)`` (``cv2.VideoCapture`` by default) up to the
    first that fails, at most ``max_index``.
    """
    if linux is None:
        linux = sys.platform.startswith("linux")
    if linux:
        return _v4l2_nodes(dev_dir, sysfs_dir)
    if not isinstance(max_index, int) or isinstance(max_index, bool) or max_index < 0:
        raise ValueError(f"max_index must be an int >= 0, got {max_index!r}")
    return _opencv_indices(open_capture, max_index)
