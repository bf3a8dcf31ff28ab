"""Reprojection residuals of one frame-set and their analytic Jacobian, split into the frame-set's own columns and
the shared ones (the layout of :mod:`puppetcam.selfcal.layout`).

Geometry: the root frame's markers ``P`` (forward kinematics with marker offsets), the root's placement in the rig
frame per shot ``X_rig = R_root @ P + t_root``, each camera ``X_c = R_rig[c] @ X_rig + t_rig[c]`` and a pinhole with
radial k1: ``u = f x (1 + k1 r^2) + cx`` with ``x = X/Z``. Residuals are predicted minus measured pixels.

Rotations are updated on the manifold: a ball joint ``R_local <- R_local @ exp(d)`` (the axis in the joint's own
frame), a hinge by its angle, a root or rig rotation ``R <- exp(d) @ R`` (the axis in the rig frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.kinematics import Skeleton, forward
from ..model.rotations import matrix_from_axis_angle, matrix_from_compact_axis_angle
from .layout import Layout


@dataclass
class Shared:
    """The shared unknowns (mutable while fitting). lengths (B,); marker_offset (M, 3) in each marker's joint
    frame; focal (C,), pp (C, 2), k1 (C,); R_rig (C, 3, 3), t_rig (C, 3): X_c = R_rig[c] @ X_rig + t_rig[c]."""

    lengths: np.ndarray
    marker_offset: np.ndarray
    focal: np.ndarray
    pp: np.ndarray
    k1: np.ndarray
    R_rig: np.ndarray
    t_rig: np.ndarray

    def copy(self):
        return Shared(*(np.array(getattr(self, k)) for k in self.__dataclass_fields__))


@dataclass
class FrameState:
    """One frame-set's unknowns: R_local (N, 3, 3), hinge (N,) radians; per shot R_root (S, 3, 3), t_root (S, 3)."""

    R_local: np.ndarray
    hinge: np.ndarray
    R_root: np.ndarray
    t_root: np.ndarray

    def copy(self):
        return FrameState(self.R_local.copy(), self.hinge.copy(), self.R_root.copy(), self.t_root.copy())


class Kinematics:
    """The template's tree as arrays for the frame-set Jacobians (built once per layout)."""

    def __init__(self, layout: Layout):
        puppet = layout.puppet
        n = len(puppet.joints)
        self.layout = layout
        skel = Skeleton(puppet)  # the solver's DOF layout: a ball's three axes, a hinge's one
        self.dof_joint, self.dof_axis = skel.dof_joint, skel.dof_axis
        self.D = len(self.dof_joint)
        self.kind = [j.dof for j in puppet.joints]
        self.axis = np.array([j.axis for j in puppet.joints], dtype=float)
        desc = np.eye(n, dtype=bool)
        for k in range(n - 1, 0, -1):
            desc[layout.parent[k]] |= desc[k]
        mj = layout.marker_joint
        self.affects = desc[self.dof_joint][:, mj].T.astype(float)  # (M, D)
        # bone b moves marker m when m's joint lies below (or is) one of b's joints
        B = layout.n_bones
        self.bone_affects = np.zeros((B, len(mj), n))  # weight of joint j's direction in bone b for marker m
        for b, joints in enumerate(layout.bone_joints):
            for j in joints:
                self.bone_affects[b, :, j] = desc[j, mj]
        self.n_geo = B + layout.n_marker_params
        self.basis = np.zeros((len(mj), 3, layout.n_marker_params))
        col = 0
        for m, basis in enumerate(layout.marker_basis):
            k = basis.shape[1]
            self.basis[m, :, col:col + k] = basis
            col += k

    def joint_lengths(self, lengths):
        L = np.array(self.layout.template_length)
        has = self.layout.bone_of_joint >= 0
        L[has] = lengths[self.layout.bone_of_joint[has]]
        return L

    def markers(self, shared: Shared, R_local):
        """(R_world, origin, P): joint frames and the markers in the root frame, P (M, 3)."""
        offset = self.joint_lengths(shared.lengths)[:, None] * self.layout.direction
        R_world, origin = forward(self.layout.parent, offset, np.ascontiguousarray(R_local))
        mj = self.layout.marker_joint
        P = origin[mj] + np.einsum("mij,mj->mi", R_world[mj], shared.marker_offset)
        return R_world, origin, P

    def apply_pose_step(self, state: FrameState, step):
        """Update R_local and hinge angles in place by the DOF step (D,)."""
        d = 0
        for i, kind in enumerate(self.kind):
            if kind == "ball":
                state.R_local[i] = state.R_local[i] @ matrix_from_compact_axis_angle(step[d:d + 3])
                d += 3
            elif kind == "hinge":
                state.hinge[i] += step[d]
                state.R_local[i] = matrix_from_axis_angle(self.axis[i], state.hinge[i])
                d += 1


def _skew(v):
    """(..., 3) -> (..., 3, 3) cross-product matrices."""
    out = np.zeros(v.shape + (3,))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def frame_residuals(kin: Kinematics, shared: Shared, state: FrameState, points_px, *, jacobian=True):
    """Residuals of one frame-set.

    points_px : (S, C, M, 2) pixels, NaN where unseen.
    Returns (r, J_local, J_shared, rows): r (n, 2) for the n seen markers, J_local (n, 2, D + 6 S), J_shared
    (n, 2, n_shared) (None without ``jacobian``), rows (S, C, M) bool of the points used (seen, in front).
    """
    r, J_local, J_shared, seen = stacked_residuals(kin, shared, [state], np.asarray(points_px)[None],
                                                   jacobian=jacobian)
    seen = seen[0]
    if not jacobian:
        return r[0][seen], None, None, seen
    return r[0][seen], J_local[0][seen], J_shared[0][seen], seen


def stacked_residuals(kin: Kinematics, shared: Shared, states, points_px, *, jacobian=True):
    """Residuals of F frame-sets of S shots each at once (the bundle's inner loop: one array operation for all of
    them instead of one per frame-set).

    states : F FrameStates; points_px : (F, S, C, M, 2) pixels, NaN where unseen.
    Returns (r, J_local, J_shared, seen): r (F, S, C, M, 2), zero where not seen; J_local (F, S, C, M, 2, D + 6 S)
    and J_shared (F, S, C, M, 2, n_shared) (None without ``jacobian``; rows of unseen points are not zeroed);
    seen (F, S, C, M) bool: the points used (seen, in front of the camera).
    """
    layout = kin.layout
    F, S, C, M, _ = points_px.shape
    R_local = np.ascontiguousarray(np.stack([st.R_local for st in states]))
    R_root = np.stack([st.R_root for st in states])  # (F, S, 3, 3)
    t_root = np.stack([st.t_root for st in states])  # (F, S, 3)
    offset = kin.joint_lengths(shared.lengths)[:, None] * layout.direction
    frames = [forward(layout.parent, offset, R) for R in R_local]
    R_world = np.stack([f[0] for f in frames])  # (F, N, 3, 3)
    origin = np.stack([f[1] for f in frames])  # (F, N, 3)
    mj = layout.marker_joint
    P = origin[:, mj] + np.einsum("fmij,mj->fmi", R_world[:, mj], shared.marker_offset)  # (F, M, 3)
    RP = np.einsum("fsij,fmj->fsmi", R_root, P)  # (F, S, M, 3)
    X_rig = RP + t_root[:, :, None, :]
    X = np.einsum("cij,fsmj->fscmi", shared.R_rig, X_rig) + shared.t_rig[None, None, :, None, :]  # (F, S, C, M, 3)
    Z = X[..., 2]
    seen = np.isfinite(points_px).all(axis=-1) & (Z > 1e-9)
    Zs = np.where(seen, Z, 1.0)
    x, y = X[..., 0] / Zs, X[..., 1] / Zs
    r2 = x * x + y * y
    k1 = shared.k1[None, None, :, None]
    dd = 1.0 + k1 * r2
    f = shared.focal[None, None, :, None]
    pp = shared.pp[None, None, :, None, :]
    pred = np.stack([f * x * dd + pp[..., 0], f * y * dd + pp[..., 1]], axis=-1)
    r = np.where(seen[..., None], pred - np.nan_to_num(points_px), 0.0)
    if not jacobian:
        return r, None, None, seen
    D, n_geo = kin.D, kin.n_geo
    # d pixel / d (x, y), then d (x, y) / d X
    duv_dxy = np.empty(x.shape + (2, 2))
    duv_dxy[..., 0, 0] = f * (dd + 2 * k1 * x * x)
    duv_dxy[..., 0, 1] = f * 2 * k1 * x * y
    duv_dxy[..., 1, 0] = duv_dxy[..., 0, 1]
    duv_dxy[..., 1, 1] = f * (dd + 2 * k1 * y * y)
    dxy_dX = np.zeros(x.shape + (2, 3))
    dxy_dX[..., 0, 0] = 1.0 / Zs
    dxy_dX[..., 0, 2] = -x / Zs
    dxy_dX[..., 1, 1] = 1.0 / Zs
    dxy_dX[..., 1, 2] = -y / Zs
    A = duv_dxy @ dxy_dX  # d pixel / d X_cam (F, S, C, M, 2, 3)
    Bm = A @ shared.R_rig[:, None]  # d pixel / d X_rig
    Cm = Bm @ R_root[:, :, None, None]  # d pixel / d P (root frame)
    # pose columns: a rotation about world axis a at joint origin o moves p by a x (p - o)
    axes = np.einsum("fdij,dj->fdi", R_world[:, kin.dof_joint], kin.dof_axis)  # (F, D, 3)
    lever = P[:, :, None, :] - origin[:, kin.dof_joint][:, None, :, :]  # (F, M, D, 3)
    dP_dpose = np.cross(axes[:, None], lever) * kin.affects[None, :, :, None]
    # shared geometric columns: bone lengths, then marker offset components
    par = layout.parent
    bone_dir = np.einsum("fnij,nj->fni", R_world[:, np.maximum(par, 0)], layout.direction)  # rest directions
    dP_dbone = np.einsum("bmn,fni->fmbi", kin.bone_affects, bone_dir)  # (F, M, B, 3)
    dP_dmark = np.einsum("fmij,mjk->fmki", R_world[:, mj], kin.basis)  # (F, M, K, 3)
    dP_dgeo = np.concatenate([dP_dbone, dP_dmark], axis=2)
    n_local = D + 6 * S
    J_local = np.zeros((F, S, C, M, 2, n_local))
    J_local[..., :D] = np.einsum("fscmij,fmdj->fscmid", Cm, dP_dpose)
    view = np.concatenate([Bm @ -_skew(RP)[:, :, None], Bm], axis=-1)  # (F, S, C, M, 2, 6)
    for s in range(S):
        J_local[:, s, ..., D + 6 * s:D + 6 * s + 6] = view[:, s]
    J_shared = np.zeros((F, S, C, M, 2, layout.n_shared))
    J_shared[..., :n_geo] = np.einsum("fscmij,fmpj->fscmip", Cm, dP_dgeo)
    ni = layout.n_intrinsic_per_camera
    s_int = layout.slices["intrinsics"].start
    s_rig = layout.slices["rig"].start
    for c in range(C):
        col = s_int + ni * c
        J_shared[:, :, c, :, 0, col] = x[:, :, c] * dd[:, :, c]
        J_shared[:, :, c, :, 1, col] = y[:, :, c] * dd[:, :, c]
        col += 1
        if layout.principal_point:
            J_shared[:, :, c, :, 0, col] = 1.0
            J_shared[:, :, c, :, 1, col + 1] = 1.0
            col += 2
        if layout.k1:
            J_shared[:, :, c, :, 0, col] = shared.focal[c] * x[:, :, c] * r2[:, :, c]
            J_shared[:, :, c, :, 1, col] = shared.focal[c] * y[:, :, c] * r2[:, :, c]
        if c > 0:
            col = s_rig + 6 * (c - 1)
            RX = np.einsum("ij,fsmj->fsmi", shared.R_rig[c], X_rig)
            J_shared[:, :, c, ..., col:col + 3] = A[:, :, c] @ -_skew(RX)
            J_shared[:, :, c, ..., col + 3:col + 6] = A[:, :, c]
    return r, J_local, J_shared, seen
