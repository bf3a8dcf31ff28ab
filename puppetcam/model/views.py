"""Geometric placement values: a figure's view in one camera and a rig of cameras with known relative poses."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rotations import check_rotation_matrix


def _frozen(a):
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def checked_transform(R, t, *, R_name, t_name, stacked=False):
    """(R, t) as read-only float64 arrays, or ValueError naming the field: R a rotation matrix (3, 3), or
    (C, 3, 3) with ``stacked`` (:func:`~puppetcam.model.rotations.check_rotation_matrix`); t finite, (3,) or
    (C, 3)."""
    R = check_rotation_matrix(R, name=R_name, stacked=stacked)
    t = np.array(t, dtype=float)
    shape = R.shape[:-1]
    if t.shape != shape or not np.isfinite(t).all():
        raise ValueError(f"{t_name} must be finite numbers of shape {shape}, got {t.shape}"
                         + (" with a non-finite value" if t.shape == shape else ""))
    R.setflags(write=False)
    t.setflags(write=False)
    return R, t


@dataclass(frozen=True)
class View:
    """Where the figure stands relative to one camera: X_cam = R_cam_from_root @ p_root + t_cam_from_root.

    R_cam_from_root : (3, 3) rotation matrix; t_cam_from_root : (3,), finite. Checked when made (ValueError).
    """

    R_cam_from_root: np.ndarray
    t_cam_from_root: np.ndarray

    def __post_init__(self):
        R, t = checked_transform(self.R_cam_from_root, self.t_cam_from_root, R_name="R_cam_from_root",
                                 t_name="t_cam_from_root")
        object.__setattr__(self, "R_cam_from_root", R)
        object.__setattr__(self, "t_cam_from_root", t)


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
        R, t = checked_transform(R, t, R_name="R_cam_from_rig", t_name="t_cam_from_rig", stacked=True)
        object.__setattr__(self, "R_cam_from_rig", R)
        object.__setattr__(self, "t_cam_from_rig", t)

    @property
    def n_cameras(self):
        return self.R_cam_from_rig.shape[0]
