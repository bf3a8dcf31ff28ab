"""Geometric placement values: a figure's view in one camera and a rig of cameras with known relative poses."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _frozen(a):
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class View:
    """Where the figure stands relative to one camera: X_cam = R_cam_from_root @ p_root + t_cam_from_root."""

    R_cam_from_root: np.ndarray
    t_cam_from_root: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "R_cam_from_root", _frozen(self.R_cam_from_root).reshape(3, 3))
        object.__setattr__(self, "t_cam_from_root", _frozen(self.t_cam_from_root).reshape(3))


@dataclass(frozen=True)
class Rig:
    """Known relative poses of the cameras (locked-rig mode): X_cam = R_cam_from_rig[c] @ X_rig + t_cam_from_rig[c].

    R_cam_from_rig : (C, 3, 3); t_cam_from_rig : (C, 3), metres (or any unit consistent with the puppet).
    """

    R_cam_from_rig: np.ndarray
    t_cam_from_rig: np.ndarray

    def __post_init__(self):
        R = _frozen(self.R_cam_from_rig)
        t = _frozen(self.t_cam_from_rig)
        if R.ndim != 3 or R.shape[1:] != (3, 3) or t.shape != (R.shape[0], 3):
            raise ValueError(f"a rig needs R_cam_from_rig (C, 3, 3) and t_cam_from_rig (C, 3), "
                             f"got {R.shape} and {t.shape}")
        if not (np.all(np.isfinite(R)) and np.all(np.isfinite(t))):
            raise ValueError("rig transforms must be finite")
        err = np.abs(np.einsum("cij,ckj->cik", R, R) - np.eye(3)).max()
        if err > 1e-6 or np.any(np.linalg.det(R) < 0):
            raise ValueError(f"rig rotations must be proper rotation matrices (orthonormality error {err:.2g})")
        object.__setattr__(self, "R_cam_from_rig", R)
        object.__setattr__(self, "t_cam_from_rig", t)

    @property
    def n_cameras(self):
        return self.R_cam_from_rig.shape[0]
