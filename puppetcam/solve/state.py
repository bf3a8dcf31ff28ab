"""The solver's unknowns and their parameter vector: pack/unpack in the tangent space.

The stored state holds rotations as matrices. The solver's parameter vector is always a *correction*
around the current state (Lowe's small incremental rotations): the internal DOF columns of
:class:`~puppetcam.model.kinematics.Skeleton` first, then six columns per pose block
(rotation increment omega, translation increment v). A block is a camera's view in free-view mode, or
the one root-in-rig pose in locked-rig mode. Composing increments into stored matrices keeps the
parameterisation free of gimbal lock.

Layout: x = [internal (D,), block 0 (omega(3), v(3)), block 1, ...], n = D + 6 B.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.kinematics import Pose, Skeleton
from . import kernel


@dataclass
class State:
    """Mutable working copy of the unknowns (the solver's own; values leave it as frozen results).

    R_local : (N, 3, 3), hinge : (N,), R_block : (B, 3, 3), t_block : (B, 3)
    A block maps root-frame points into its frame: y = R_block @ p + t_block.
    """

    R_local: np.ndarray
    hinge: np.ndarray
    R_block: np.ndarray
    t_block: np.ndarray

    def copy(self):
        return State(self.R_local.copy(), self.hinge.copy(), self.R_block.copy(), self.t_block.copy())

    @property
    def pose(self):
        return Pose(self.R_local.copy(), self.hinge.copy())

    @classmethod
    def from_pose(cls, pose, R_block, t_block):
        return cls(np.array(pose.R_local, dtype=float), np.array(pose.hinge_angle, dtype=float),
                   np.array(R_block, dtype=float).reshape(-1, 3, 3), np.array(t_block, dtype=float).reshape(-1, 3))


def n_params(skel: Skeleton, n_blocks):
    return skel.n_internal + 6 * n_blocks


def retract(skel: Skeleton, state: State, x):
    """The state moved by the correction ``x`` (shape (n,)): a new State, ``state`` is untouched.

    Ball joints: R <- R @ exp(dx) (rotation about the joint's own axes); hinges: angle += dx; blocks:
    R <- exp(omega) @ R and t <- t + v, so omega rotates the figure about its own root, not about the camera.
    """
    return State(*kernel.retract(skel.ball_joints, skel.ball_cols, skel.hinge_joints, skel.hinge_cols,
                                 skel.hinge_axes, state.R_local, state.hinge, state.R_block, state.t_block,
                                 np.ascontiguousarray(x, dtype=float)))


def prior_weights(skel: Skeleton, n_blocks, *, sigma_view_rot, sigma_view_t):
    """Diagonal of W (W_ii = 1 / sigma_i) in the layout above: shape (n,)."""
    D = skel.n_internal
    w = np.empty(D + 6 * n_blocks)
    w[:D] = 1.0 / skel.dof_sigma
    view = w[D:].reshape(n_blocks, 6)
    view[:, :3] = 1.0 / sigma_view_rot
    view[:, 3:] = 1.0 / sigma_view_t
    return w
