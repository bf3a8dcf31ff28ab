"""Joint limits: the per-iteration 2*pi correction, limit violations and the final canonicalisation.

Lowe's "valid ranges": a hinge angle far outside its range is brought back by a multiple of 2*pi after each
iteration. At the end, an elbow (knee) outside its range is replaced by the equivalent configuration
(parent ball joint turned half a turn about the bone, hinge angle negated), which gives identical joint
positions when the hinge axis is perpendicular to the bone.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.kinematics import Skeleton
from ..model.rotations import matrix_from_axis_angle, euler_from_matrix, wrap_angle
from .state import State

TWO_PI = 2.0 * math.pi


def _interval_distance(value, lo, hi):
    return np.maximum(lo - value, 0.0) + np.maximum(value - hi, 0.0)


def _hinges_outside(skel, hinge):
    theta = hinge[skel.hinge_joints]
    return skel.hinge_joints[(theta < skel.hinge_limits[:, 0]) | (theta > skel.hinge_limits[:, 1])]


def wrap_hinges(skel: Skeleton, state: State):
    """Correct, in place, each hinge angle outside its range by the multiple of 2*pi that brings it closest."""
    for i in _hinges_outside(skel, state.hinge):
        j = skel.puppet.joints[i]
        lo, hi = j.limits[0]
        theta = state.hinge[i]
        if lo <= theta <= hi:
            continue
        centre = 0.5 * (lo + hi)
        wrapped = centre + float(wrap_angle(theta - centre))
        if _interval_distance(wrapped, lo, hi) < _interval_distance(theta, lo, hi) - 1e-12:
            state.hinge[i] = wrapped
            state.R_local[i] = matrix_from_axis_angle(j.axis, wrapped)


def joint_violation(joint, R_local, hinge_angle):
    """How far one joint lies outside its limits, radians (0 inside); the best Euler branch for balls."""
    if joint.dof == "hinge":
        return float(_interval_distance(hinge_angle, *joint.limits[0]))
    if joint.dof == "ball":
        angles = euler_from_matrix(joint.euler, R_local)  # (2, 3): both branches
        lo, hi = joint.limits[:, 0], joint.limits[:, 1]
        # an angle inside only after a whole turn is inside: ranges may reach past +-pi
        per_angle = np.minimum.reduce([_interval_distance(angles + s, lo, hi) for s in (0.0, TWO_PI, -TWO_PI)])
        return float(per_angle.sum(axis=1).min())
    return 0.0


def violations(skel: Skeleton, R_local, hinge):
    """Per-joint limit violation, radians: ndarray, shape (N,)."""
    return np.array([joint_violation(j, R_local[i], hinge[i]) for i, j in enumerate(skel.puppet.joints)])


def canonicalise(skel: Skeleton, state: State):
    """Final validation, in place: flip out-of-range hinges whose parent is a ball joint.

    Returns the joint indices that were flipped. Only flips that reduce the pair's total violation are kept,
    and, for a puppet with markers off their joints' centres, only those that leave every marker where it was
    (the half turn about the bone moves a marker that sits off it).
    """
    joints = skel.puppet.joints
    flipped = []
    tolerance = 1e-9 * skel.puppet.height_m
    for h in _hinges_outside(skel, state.hinge):
        jh = joints[h]
        b = jh.parent
        if joints[b].dof != "ball" or joint_violation(jh, None, state.hinge[h]) == 0.0:
            continue
        norm = np.linalg.norm(jh.offset_m)
        child_offsets = [joints[k].offset_m for k in skel.puppet.children(h)]
        if norm < 1e-9 or not child_offsets:
            continue
        bone = jh.offset_m / norm
        if abs(bone @ jh.axis) > 1e-6:
            continue  # the flip would move the joints: not a canonicalisation
        before = joint_violation(joints[b], state.R_local[b], 0.0) + joint_violation(jh, None, state.hinge[h])
        R_b = state.R_local[b] @ matrix_from_axis_angle(bone, math.pi)
        theta = -state.hinge[h]
        lo, hi = jh.limits[0]
        centre = 0.5 * (lo + hi)
        theta = centre + float(wrap_angle(theta - centre))
        after = joint_violation(joints[b], R_b, 0.0) + joint_violation(jh, None, theta)
        if after < before - 1e-12:
            if skel.has_marker_offsets:
                trial = np.array(state.R_local)
                trial[b] = R_b
                trial[h] = matrix_from_axis_angle(jh.axis, theta)
                moved = np.abs(skel.marker_positions(trial) - skel.marker_positions(state.R_local)).max()
                if moved > tolerance:
                    continue
            state.R_local[b] = R_b
            state.hinge[h] = theta
            state.R_local[h] = matrix_from_axis_angle(jh.axis, theta)
            flipped.append(int(h))
    return flipped
