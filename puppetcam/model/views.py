"""Geometric placement values: a figure's view in one camera and a rig of cameras with known relative poses."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rotations import check_rotation_matrix


def _frozen(a):
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _finite_vectors(t, name, shape):
    """``t`` as a frozen float array of ``shape``, or ValueError naming ``name``."""
    t = _frozen(t)
    if t.shape != shape or not np.all(np.isfinite(t)):
        raise ValueError(f"{name} must be finite numbers of shape {shape}, got {t.shape}"
                         + ("" if t.shape != shape else " with a non-finite value"))
    return t


@dataclass(frozen=True)
class View:
    """Where the figure stands relative to one camera: X_cam = R_cam_from_root @ p_root + t_cam_from_root.

    R_cam_from_root : (3, 3) rotation matrix; t_cam_from_root : (3,), finite. Checked when made (ValueError).
    """

    R_cam_from_root: np.ndarray
    t_cam_from_root: np.ndarray

    def __post_init__(self):
        R = check_rotation_matrix(self.R_cam_from_root, name="R_cam_from_root")
        R.setflags(write=False)
        object.__setattr__(self, "R_cam_from_root", R)
        object.__setattr__(self, "t_cam_from_root", _finite_vectors(self.t_cam_from_root, "t_cam_from_root", (3,)))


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
        R = check_rotation_matrix(R, name="R_cam_from_rig", stacked=True)
        R.setflags(write=False)
        t = _finite_vectors(t, "t_cam_from_rig", R.shape[:1] + (3,))
        object.__setattr__(self, "R_cam_from_rig", R)
        object.__setattr__(self, "t_cam_from_rig", t)

    @property
    def n_cameras(self):
        return self.R_cam_from_rig.shape[0]
