"""A small reader for BVH motion-capture files (hierarchy, channels, frames) with forward kinematics.

Rotation channels compose in the order the file lists them (``Zrotation Yrotation Xrotation`` means
R = Rz @ Ry @ Rx), each joint's frame is ``parent @ translate(offset + position channels) @ R``. Positions are
in the file's own units. End Sites are kept as joints without channels named ``<parent>_end``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import FileFormatError
from ..model.batch_rotations import matrices_from_angles

_AXES = {"Xrotation": 0, "Yrotation": 1, "Zrotation": 2}
_POS = {"Xposition": 0, "Yposition": 1, "Zposition": 2}


@dataclass(frozen=True)
class BvhMotion:
    """names : (J,) joint names; parent : (J,) int, -1 for the root; offset : (J, 3); channels : per joint a
    tuple of channel names; frame_time_s : seconds per frame; data : (F, C) channel values (degrees for
    rotations), columns in joint order then channel order."""

    names: tuple
    parent: np.ndarray
    offset: np.ndarray
    channels: tuple
    frame_time_s: float
    data: np.ndarray

    @property
    def frames(self):
        return self.data.shape[0]

    def index(self, name):
        try:
            return self.names.index(name)
        except ValueError:
            raise ValueError(f"BVH has no joint {name!r}; it has {', '.join(self.names)}") from None

    def world(self):
        """Joint frames of every frame: rotations (F, J, 3, 3) and positions (F, J, 3)."""
        n_f, n_j = self.frames, len(self.names)
        R = np.zeros((n_f, n_j, 3, 3))
        P = np.zeros((n_f, n_j, 3))
        col = 0
        for j in range(n_j):
            local_t = np.tile(self.offset[j], (n_f, 1))
            local_R = np.tile(np.eye(3), (n_f, 1, 1))
            for ch in self.channels[j]:
                v = self.data[:, col]
                col += 1
                if ch in _POS:
                    local_t[:, _POS[ch]] += v
                else:
                    local_R = local_R @ matrices_from_angles(_AXES[ch], np.radians(v))
            p = self.parent[j]
            if p < 0:
                R[:, j], P[:, j] = local_R, local_t
            else:
                R[:, j] = R[:, p] @ local_R
                P[:, j] = P[:, p] + np.einsum("fab,fb->fa", R[:, p], local_t)
        return R, P


def load_bvh(path):
    """Read a BVH file; FileFormatError names the file and line when it is malformed."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except FileNotFoundError:
        raise FileFormatError(path, "", "no such BVH file") from None
    names, parent, offset, channels = [], [], [], []
    stack = []
    i = 0

    def err(line_no, problem):
        return FileFormatError(path, f"line {line_no + 1}", problem)

    while i < len(lines) and lines[i].strip() != "MOTION":
        tok = lines[i].split()
        if not tok:
            i += 1
            continue
        key = tok[0]
        if key in ("ROOT", "JOINT") or (key == "End" and len(tok) > 1 and tok[1] == "Site"):
            if key == "End":
                if not stack:
                    raise err(i, "End Site outside a joint")
                name = f"{names[stack[-1]]}_end"
            else:
                if len(tok) < 2:
                    raise err(i, f"{key} without a name")
                name = tok[1]
            names.append(name)
            parent.append(stack[-1] if stack else -1)
            offset.append(np.zeros(3))
            channels.append(())
            pending = len(names) - 1
        elif key == "{":
            stack.append(pending)
        elif key == "}":
            if not stack:
                raise err(i, "unbalanced '}'")
            stack.pop()
        elif key == "OFFSET":
            try:
                offset[stack[-1]] = np.array([float(v) for v in tok[1:4]])
            except (ValueError, IndexError):
                raise err(i, "OFFSET needs three numbers") from None
        elif key == "CHANNELS":
            try:
                n = int(tok[1])
            except (ValueError, IndexError):
                raise err(i, "CHANNELS needs a count") from None
            chans = tuple(tok[2:2 + n])
            if len(chans) != n or any(c not in _AXES and c not in _POS for c in chans):
                raise err(i, f"bad channel list {' '.join(tok[2:])!r}")
            channels[stack[-1]] = chans
        i += 1
    if not names or i >= len(lines):
        raise FileFormatError(path, "", "no HIERARCHY or no MOTION section")
    try:
        n_frames = int(lines[i + 1].split(":")[1])
        frame_time = float(lines[i + 2].split(":")[1])
    except (IndexError, ValueError):
        raise err(i + 1, "expected 'Frames: N' and 'Frame Time: T'") from None
    n_ch = sum(len(c) for c in channels)
    rows = [ln.split() for ln in lines[i + 3:] if ln.strip()]
    if len(rows) < n_frames:
        raise FileFormatError(path, "MOTION", f"says {n_frames} frames, holds {len(rows)}")
    try:
        data = np.array([[float(v) for v in r] for r in rows[:n_frames]])
    except ValueError:
        raise FileFormatError(path, "MOTION", "non-numeric channel value") from None
    if data.shape != (n_frames, n_ch):
        raise FileFormatError(path, "MOTION", f"expected {n_ch} values per frame, got {data.shape[1:]}")
    if not math.isfinite(frame_time) or frame_time <= 0:
        raise FileFormatError(path, "Frame Time", f"must be positive, got {frame_time}")
    return BvhMotion(tuple(names), np.array(parent), np.array(offset), tuple(channels), frame_time, data)
