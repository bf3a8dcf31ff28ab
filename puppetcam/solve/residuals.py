"""Reprojection residuals and their analytic Jacobian, all cameras at once.

For camera c with pose block b: X = R_c0 (R_b p + t_b) + t_c0, where (R_c0, t_c0) is the fixed
camera-from-rig transform (identity in free-view mode). Measurements are normalised image coordinates
(undistorted, focal-length units); residuals are scaled by each camera's focal length so they read as
pixels. The Jacobian chains dp/dtheta = a x (p - o) (tree structure, from the Skeleton) through the view
and the pinhole projection; the loops themselves are compiled in :mod:`puppetcam.solve.kernel`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.kinematics import Skeleton
from . import kernel
from .state import State


@dataclass(frozen=True)
class Problem:
    """One frame-set's measurements, ready for the solver.

    uv : (C, M, 2) normalised measured points (NaN where missing)
    observed : (C, M) bool
    focal_px : (C,) scale from normalised units to pixels
    cam_block : (C,) int, the pose block of each camera
    R_cam_from_rig, t_cam_from_rig : (C, 3, 3), (C, 3); identity and zero in free-view mode
    locked : the cameras' relative poses are known (one pose block, the root in the rig frame)
    """

    uv: np.ndarray
    observed: np.ndarray
    focal_px: np.ndarray
    cam_block: np.ndarray
    R_cam_from_rig: np.ndarray
    t_cam_from_rig: np.ndarray
    locked: bool = False

    def __post_init__(self):
        # row bookkeeping of the observed markers, used by every linearisation
        cam, marker = (np.ascontiguousarray(a) for a in np.nonzero(self.observed))
        object.__setattr__(self, "obs_camera", cam)
        object.__setattr__(self, "obs_marker", marker)
        object.__setattr__(self, "obs_uv", self.uv[cam, marker])
        object.__setattr__(self, "obs_focal", self.focal_px[cam])
        object.__setattr__(self, "n_blocks", int(self.cam_block.max()) + 1)

    @property
    def n_cameras(self):
        return self.uv.shape[0]

    @property
    def free_views(self):
        return not self.locked

    def with_observed(self, observed):
        """The same measurements with only the entries of ``observed`` (C, M) counted."""
        return Problem(self.uv, self.observed & observed, self.focal_px, self.cam_block, self.R_cam_from_rig,
                       self.t_cam_from_rig, self.locked)

    def for_cameras(self, cameras):
        """The measurements of a subset of the cameras, as a free-view problem of its own."""
        cameras = list(cameras)
        if not self.free_views:
            raise ValueError("a locked-rig problem cannot be split by camera")
        k = len(cameras)
        return Problem(self.uv[cameras], self.observed[cameras], self.focal_px[cameras], np.arange(k),
                       np.tile(np.eye(3), (k, 1, 1)), np.zeros((k, 3)))



def kernel_args(skel: Skeleton, problem: Problem):
    """The skeleton and problem arrays as the compiled kernels take them (the skeleton part is cached)."""
    sk = skel.__dict__.get("_lm_args")
    if sk is None:
        # contiguous float offsets: the kernels are compiled for that layout
        fields = {**{name: getattr(skel, name) for name in kernel.SK_FIELDS},
                  "marker_offset": np.ascontiguousarray(skel.marker_offset, dtype=float)}
        sk = skel._lm_args = tuple(fields[name] for name in kernel.SK_FIELDS)
    pb = (problem.cam_block, problem.R_cam_from_rig, problem.t_cam_from_rig, problem.obs_camera,
          problem.obs_marker, problem.obs_uv, problem.obs_focal, problem.n_blocks)
    return sk, pb


def residuals(skel: Skeleton, problem: Problem, state: State, *, huber_px=None):
    """Pixel residuals (measured - projected) of observed markers and the robust cost.

    Returns (res (C, M, 2) with zeros where unobserved, cost float); res is None and cost inf when an
    observed marker lies at or behind its camera.
    """
    _, _, cost, raw = linearise(skel, problem, state, huber_px=huber_px)
    if raw is None:
        return None, np.inf
    out = np.zeros(problem.uv.shape)
    out[problem.obs_camera, problem.obs_marker] = raw
    return out, cost


def residual_vector(skel: Skeleton, problem: Problem, state: State):
    """Flat pixel residuals (2m,) of the observed markers, or None for an invalid state (for outside optimisers)."""
    sk, pb = kernel_args(skel, problem)
    res, _, valid = kernel.linearise(*sk[:kernel.SK_RESIDUAL_FIELDS], state.R_local, state.R_block, state.t_block, *pb,
                                     False)
    return res.reshape(-1) if valid else None


def linearise(skel: Skeleton, problem: Problem, state: State, *, huber_px=None):
    """Residual vector e and Jacobian J of the projection (so that J x ~ e for the correction x).

    Rows are the observed markers' (u, v) in camera-major order, IRLS-weighted when ``huber_px`` is set.
    Returns (e (2m,), J (2m, n), cost float, res (m, 2) unweighted pixel residuals); all but the cost are
    None, and the cost inf, for an invalid state.
    """
    sk, pb = kernel_args(skel, problem)
    e, J, cost, raw = kernel.linearise_robust(sk, pb, state.R_local, state.R_block, state.t_block,
                                              -1.0 if huber_px is None else float(huber_px))
    if not np.isfinite(cost):
        return None, None, np.inf, None
    return e, J, cost, raw
