"""Poses of a puppet and their forward kinematics, with the tree-structured Jacobian.

A :class:`Pose` holds one local rotation per joint (identity for fixed joints). Ball joints store a
rotation matrix, never Euler angles, so nothing here has gimbal lock; hinges also keep their raw angle so
that the solver can correct it by multiples of 2*pi. Everything is in the root (pelvis) frame: the root's
own placement in a camera or the world is a *view*, handled by :mod:`puppetcam.solve`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .puppet import Puppet
from .rotations import matrix_from_axis_angle, cross, euler_from_matrix, matrix_from_euler


@njit(cache=True, nogil=True)
def _matmul3(A, B, out):
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@njit(cache=True, nogil=True)
def _matvec3(A, x, out):
    for i in range(3):
        out[i] = A[i, 0] * x[0] + A[i, 1] * x[1] + A[i, 2] * x[2]


@njit(cache=True, nogil=True)
def forward(parent, offset, R_local):
    """Joint frames in the root frame: R_world (N, 3, 3), origin (N, 3). Joints are ordered parents first."""
    n = parent.shape[0]
    R_world = np.empty((n, 3, 3))
    origin = np.zeros((n, 3))
    R_world[0] = R_local[0]
    for i in range(1, n):
        p = parent[i]
        for a in range(3):
            origin[i, a] = origin[p, a] + R_world[p, a, 0] * offset[i, 0] + R_world[p, a, 1] * offset[i, 1] \
                + R_world[p, a, 2] * offset[i, 2]
        _matmul3(R_world[p], R_local[i], R_world[i])
    return R_world, origin


@dataclass(frozen=True)
class Pose:
    """Internal pose of a puppet.

    R_local : ndarray, shape (N, 3, 3)   rotation of each joint relative to its rest orientation
    hinge_angle : ndarray, shape (N,)    the angle of each hinge joint, radians (0 elsewhere)
    """

    R_local: np.ndarray
    hinge_angle: np.ndarray

    def __post_init__(self):
        for arr in (self.R_local, self.hinge_angle):
            arr.setflags(write=False)


def rest_pose(puppet: Puppet) -> Pose:
    n = len(puppet.joints)
    return Pose(np.tile(np.eye(3), (n, 1, 1)), np.zeros(n))


def pose_from_angles(puppet: Puppet, angles) -> Pose:
    """Pose from the DOF vector in joint order: Euler angles (the joint's sequence) for balls, the angle for hinges.

    angles : ndarray, shape (puppet.n_internal,), radians
    """
    angles = np.asarray(angles, dtype=float)
    if angles.shape != (puppet.n_internal,):
        raise ValueError(f"angles must have shape ({puppet.n_internal},) for puppet {puppet.name!r}, "
                         f"got {angles.shape}")
    R = np.tile(np.eye(3), (len(puppet.joints), 1, 1))
    hinge = np.zeros(len(puppet.joints))
    k = 0
    for i, j in enumerate(puppet.joints):
        if j.dof == "ball":
            R[i] = matrix_from_euler(j.euler, angles[k:k + 3])
        elif j.dof == "hinge":
            hinge[i] = angles[k]
            R[i] = matrix_from_axis_angle(j.axis, angles[k])
        k += j.n_dof
    return Pose(R, hinge)


def _limit_excess(angles, limits):
    lo, hi = limits[:, 0], limits[:, 1]
    return float(np.sum(np.maximum(lo - angles, 0.0) + np.maximum(angles - hi, 0.0)))


def angles_from_pose(puppet: Puppet, pose: Pose):
    """The DOF vector of a pose (inverse of :func:`pose_from_angles`). Of the two Euler solutions of a ball
    joint (each angle taken within a whole turn of its range) the one nearer the joint's limits is returned.
    Returns ndarray, shape (puppet.n_internal,), radians."""
    out = []
    for i, j in enumerate(puppet.joints):
        if j.dof == "ball":
            candidates = []
            for branch in euler_from_matrix(j.euler, pose.R_local[i]):
                # shift each angle by a turn when that brings it inside its range
                shifted = np.array([min((a + s for s in (0.0, 2 * np.pi, -2 * np.pi)),
                                        key=lambda v, k=k: _limit_excess(np.array([v]), j.limits[k:k + 1]))
                                    for k, a in enumerate(branch)])
                candidates.append(shifted)
            out.extend(min(candidates, key=lambda a: _limit_excess(a, j.limits)))
        elif j.dof == "hinge":
            out.append(pose.hinge_angle[i])
    return np.array(out)


class Skeleton:
    """A puppet compiled for fast kinematics: parent indices, offsets and the DOF columns.

    DOF columns follow joint order: three per ball joint (incremental rotations about the joint's own
    x, y, z axes, applied on the right of its stored rotation), one per hinge (its axis).
    """

    def __init__(self, puppet: Puppet):
        self.puppet = puppet
        self.parent = np.array([j.parent for j in puppet.joints])
        self.offset = np.array([j.offset_m for j in puppet.joints])
        self.fixed = np.array([j.dof == "fixed" for j in puppet.joints])
        self.marker_joints = np.array(puppet.marker_joints)
        # each marker's centre in its joint's frame (issue 14); all zero: markers at the joint centres, and then
        # every computation below is the one from before offsets existed
        self.marker_offset = puppet.marker_offsets_m
        self.has_marker_offsets = bool(np.any(self.marker_offset != 0))
        n = len(puppet.joints)
        dof_joint, dof_axis, sigma = [], [], []
        for i, j in enumerate(puppet.joints):
            if j.dof == "ball":
                dof_joint += [i, i, i]
                dof_axis += list(np.eye(3))
            elif j.dof == "hinge":
                dof_joint.append(i)
                dof_axis.append(j.axis)
            sigma.extend(j.sigma)
        self.dof_joint = np.array(dof_joint, dtype=int)
        self.dof_axis = np.array(dof_axis, dtype=float).reshape(-1, 3)
        self.dof_sigma = np.array(sigma, dtype=float)
        self.dof_count = np.bincount(np.array(dof_joint, dtype=int), minlength=n) if dof_joint else np.zeros(n, int)
        self.hinge_joints = np.array([i for i, j in enumerate(puppet.joints) if j.dof == "hinge"], dtype=int)
        self.hinge_cols = np.array([d for d, i in enumerate(dof_joint) if puppet.joints[i].dof == "hinge"], dtype=int)
        self.hinge_limits = np.array([puppet.joints[i].limits[0] for i in self.hinge_joints]).reshape(-1, 2)
        self.hinge_axes = np.array([puppet.joints[i].axis for i in self.hinge_joints], dtype=float).reshape(-1, 3)
        self.dof_code = np.array([{"fixed": 0, "hinge": 1, "ball": 2}[j.dof] for j in puppet.joints])
        self.hinge_axis_all = np.array([j.axis for j in puppet.joints], dtype=float)
        kids = [[k for k in range(n) if self.parent[k] == i] for i in range(n)]
        self.child_ptr = np.cumsum([0] + [len(c) for c in kids])
        self.child_idx = np.array([k for c in kids for k in c], dtype=int)
        self.ball_joints = np.array([i for i, j in enumerate(puppet.joints) if j.dof == "ball"], dtype=int)
        self.ball_cols = np.array([dof_joint.index(i) for i in self.ball_joints], dtype=int)
        # descendant[i, k]: joint k lies in the subtree of joint i (itself included)
        desc = np.eye(n, dtype=bool)
        for k in range(n - 1, 0, -1):  # parents first, so walk children before their parents
            desc[self.parent[k]] |= desc[k]
        self.descendant = desc
        # affects[m, d]: DOF column d moves marker m; the Jacobian is computed only for these pairs
        self.affects = desc[self.dof_joint][:, self.marker_joints].T.copy()
        self.pair_marker, self.pair_dof = np.nonzero(self.affects)
        self._pair_joint = self.dof_joint[self.pair_dof]
        self._pair_point = self.marker_joints[self.pair_marker]
        self.n_internal = len(self.dof_joint)
        self.core_rows, self.core_rigid = puppet.core_markers()
        self.rigid_markers = np.zeros(len(self.marker_joints), dtype=bool)
        self.rigid_markers[list(puppet.rigid_root_markers())] = True
        self.rest_markers = self.marker_positions(np.tile(np.eye(3), (n, 1, 1)))
        self.rest_markers.setflags(write=False)

    def forward(self, R_local):
        """Joint frames in the root frame.

        R_local : ndarray, shape (N, 3, 3)
        Returns (R_world, origin): shapes (N, 3, 3) and (N, 3).
        """
        return forward(self.parent, self.offset, np.ascontiguousarray(R_local, dtype=float))

    def markers_from_frames(self, R_world, origin):
        """Marker centres from the joint frames of :meth:`forward`: origin + R_world @ marker_offset per marker.

        R_world : ndarray, shape (N, 3, 3); origin : ndarray, shape (N, 3). Returns ndarray, shape (M, 3).
        """
        points = origin[self.marker_joints]
        if self.has_marker_offsets:
            points = points + np.matmul(R_world[self.marker_joints], self.marker_offset[:, :, None])[:, :, 0]
        return points

    def marker_positions(self, R_local):
        """Marker centres in the root frame: ndarray, shape (M, 3)."""
        return self.markers_from_frames(*self.forward(R_local))

    def marker_jacobian(self, R_world, origin):
        """Derivatives of marker positions with respect to the DOF columns.

        For a rotation about world axis a at joint origin o, dp/dtheta = a x (p - o) for every marker p in the
        joint's subtree (the joint's own marker included: it moves when it sits off the centre) and zero
        elsewhere. Returns ndarray, shape (M, D, 3).
        """
        axes = np.matmul(R_world[self._pair_joint], self.dof_axis[self.pair_dof][:, :, None])[:, :, 0]
        points = self.markers_from_frames(R_world, origin)
        lever = points[self.pair_marker] - origin[self._pair_joint]
        out = np.zeros((len(self.marker_joints), self.n_internal, 3))
        out[self.pair_marker, self.pair_dof] = cross(axes, lever)
        return out


def marker_positions(puppet: Puppet, pose: Pose):
    """Marker centres of ``pose`` in the root frame, rows in ``puppet.marker_names`` order: shape (M, 3)."""
    return Skeleton(puppet).marker_positions(pose.R_local)


def joint_positions(puppet: Puppet, pose: Pose):
    """Every joint's origin in the root frame: shape (N, 3)."""
    return Skeleton(puppet).forward(pose.R_local)[1]
