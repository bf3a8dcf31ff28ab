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
    """

    uv: np.ndarray
    observed: np.ndarray
    focal_px: np.ndarray
    cam_block: np.ndarray
    R_cam_from_rig: np.ndarray
    t_cam_from_rig: np.ndarray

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
        return self.n_blocks == self.n_cameras

    def with_observed(self, observed):
        """The same measurements with only the entries of ``observed`` (C, M) counted."""
        return Problem(self.uv, self.observed & observed, self.focal_px, self.cam_block, self.R_cam_from_rig,
                       self.t_cam_from_rig)

    def for_cameras(self, cameras):
        """The measurements of a subset of the cameras, as a free-view problem of its own."""
        cameras = list(cameras)
        if not self.free_views:
            raise ValueError("a locked-rig problem cannot be split by camera")
        k = len(cameras)
        return Problem(self.uv[cameras], self.observed[cameras], self.focal_px[cameras], np.arange(k),
                       np.tile(np.eye(3), (k, 1, 1)), np.zeros((k, 3)))



def camera_transforms(problem: Problem, state: State):
    """Per-camera camera-from-root rotation and translation: (C, 3, 3), (C, 3)."""
    Rb = state.R_block[problem.cam_block]
    tb = state.t_block[problem.cam_block]
    R = problem.R_cam_from_rig @ Rb
    t = np.einsum("cij,cj->ci", problem.R_cam_from_rig, tb) + problem.t_cam_from_rig
    return R, t


def project(skel: Skeleton, problem: Problem, state: State):
    """Camera-frame marker positions X (C, M, 3) and normalised projections (C, M, 2) of ``state``."""
    P = skel.marker_positions(state.R_local)
    R, t = camera_transforms(problem, state)
    X = np.einsum("cij,mj->cmi", R, P) + t[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = X[..., :2] / X[..., 2:3]
    return X, uv


def huber_weights(r2, k):
    """IRLS weights per marker from squared pixel residual norms r2 (any shape): 1 inside k, k/|r| outside."""
    if k is None:
        return None
    r = np.sqrt(r2)
    return np.where(r <= k, 1.0, k / np.maximum(r, 1e-300))


def robust_cost(r2, k):
    """Sum of the Huber loss (or plain squares when k is None) over squared residual norms r2."""
    if k is None:
        return float(r2.sum())
    r = np.sqrt(r2)
    return float(np.where(r <= k, r2, 2.0 * k * r - k * k).sum())


def _kernel(skel: Skeleton, problem: Problem, state: State, want_jacobian):
    return kernel.linearise(skel.parent, skel.offset, skel.marker_joints, skel.dof_joint, skel.dof_axis,
                            skel.pair_marker, skel.pair_dof, state.R_local, state.R_block, state.t_block,
                            problem.cam_block, problem.R_cam_from_rig, problem.t_cam_from_rig,
                            problem.obs_camera, problem.obs_marker, problem.obs_uv, problem.obs_focal,
                            problem.n_blocks, want_jacobian)


def residuals(skel: Skeleton, problem: Problem, state: State, *, huber_px=None):
    """Pixel residuals (measured - projected) of observed markers and the robust cost.

    Returns (res (C, M, 2) with zeros where unobserved, cost float); res is None and cost inf when an
    observed marker lies at or behind its camera.
    """
    res, _, valid = _kernel(skel, problem, state, False)
    if not valid:
        return None, np.inf
    out = np.zeros(problem.uv.shape)
    out[problem.obs_camera, problem.obs_marker] = res
    return out, robust_cost(np.einsum("mk,mk->m", res, res), huber_px)


def linearise(skel: Skeleton, problem: Problem, state: State, *, huber_px=None):
    """Residual vector e and Jacobian J of the projection (so that J x ~ e for the correction x).

    Rows are the observed markers' (u, v) in camera-major order, IRLS-weighted when ``huber_px`` is set.
    Returns (e (2m,), J (2m, n), cost float, res (m, 2) unweighted pixel residuals); all but the cost are
    None, and the cost inf, for an invalid state.
    """
    res, J, valid = _kernel(skel, problem, state, True)
    if not valid:
        return None, None, np.inf, None
    raw = res
    r2 = np.einsum("mk,mk->m", res, res)
    cost = robust_cost(r2, huber_px)
    w = huber_weights(r2, huber_px)
    if w is not None:
        sw = np.sqrt(w)
        res = res * sw[:, None]
        J = J * sw[:, None, None]
    return res.reshape(-1), J.reshape(res.size, -1), cost, raw
