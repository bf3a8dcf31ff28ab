"""Retarget a human motion-capture clip (BVH, CMU naming) onto the puppet.

Per frame: the rigid torso takes the frame spanned by the hip and shoulder lines (up from mid-hips to
mid-shoulders, left from the right to the left hip and shoulder); each limb's ball joint turns its rest
direction onto the human upper limb and its hinge's bending plane onto the plane of the upper and lower limb;
hinges take the angle between the two; every angle is then clipped into the puppet's limits. The root follows
the human hips scaled by the ratio of leg lengths; ``in_place`` removes the straight-line horizontal drift so
a walk stays in front of the cameras.

The geometric step works on joint positions, whatever their source: :func:`motion_from_positions` (and
:func:`raw_limb_poses`, the same before clipping) serve :func:`retarget_bvh` and
:func:`puppetcam.synth.deepmimic.retarget_deepmimic`.

Data credit (the CMU clip in ``../shared/motion``): "The data used in this project was obtained from
mocap.cs.cmu.edu. The database was created with funding from NSF EIA-0196217."
"""

from __future__ import annotations

import numpy as np

from ..model.kinematics import Pose, angles_from_pose, pose_from_angles
from ..model.puppet import Puppet
from ..model.rotations import matrix_from_axis_angle
from .bvh_motion import BvhMotion
from .motion import PuppetMotion, clip_to_limits

CMU_CREDIT = ("The data used in this project was obtained from mocap.cs.cmu.edu. "
              "The database was created with funding from NSF EIA-0196217.")

# puppet limb joint -> (BVH joint at it, BVH joint at its child, BVH joint at the grandchild)
CMU_LIMBS = {
    "l_shoulder": ("LeftArm", "LeftForeArm", "LeftHand"),
    "r_shoulder": ("RightArm", "RightForeArm", "RightHand"),
    "l_hip": ("LeftUpLeg", "LeftLeg", "LeftFoot"),
    "r_hip": ("RightUpLeg", "RightLeg", "RightFoot"),
}


def _normalise(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _frame_from(c0, b0):
    """Orthonormal matrix with columns c0, b0, c0 x b0 (b0 made orthogonal to c0)."""
    c0 = _normalise(c0)
    b0 = _normalise(b0 - np.dot(b0, c0) * c0)
    return np.stack([c0, b0, np.cross(c0, b0)], axis=1)


def _resample(P, src_fps, fps, speed):
    """Linear resampling of positions (F, J, 3) to ``fps`` playing at ``speed``."""
    duration = (P.shape[0] - 1) / src_fps / speed
    t_out = np.arange(0.0, duration + 1e-9, 1.0 / fps) * speed * src_fps
    i0 = np.clip(np.floor(t_out).astype(int), 0, P.shape[0] - 1)
    i1 = np.clip(i0 + 1, 0, P.shape[0] - 1)
    w = (t_out - i0)[:, None, None]
    return (1 - w) * P[i0] + w * P[i1]


def retarget_bvh(puppet: Puppet, bvh: BvhMotion, *, fps=30.0, speed=1.0, in_place=True, limbs=None):
    """A :class:`PuppetMotion` from a BVH clip. limbs : mapping like :data:`CMU_LIMBS`."""
    limbs = CMU_LIMBS if limbs is None else limbs
    if not fps > 0 or not speed > 0:
        raise ValueError(f"fps and speed must be positive, got {fps}, {speed}")
    for name in limbs:
        puppet.index(name)
    _, P_all = bvh.world()
    P = _resample(P_all, 1.0 / bvh.frame_time_s, fps, speed)
    at = {name: P[:, bvh.index(name)] for trio in limbs.values() for name in trio}
    return motion_from_positions(puppet, at, limbs, fps=fps, in_place=in_place, label="bvh")


def motion_from_positions(puppet: Puppet, at, limbs, *, fps, in_place=True, label="", bend=None):
    """A :class:`PuppetMotion` from human joint positions, every angle clipped into the puppet's limits.

    at : mapping human joint name -> ndarray, shape (F, 3), world positions (y up; any unit) sampled at ``fps``;
    limbs : puppet limb joint -> (human joint at it, at its child, at the grandchild), with entries for
    l_hip, r_hip, l_shoulder and r_shoulder (the torso frame and the scale come from them); bend : see
    :func:`raw_limb_poses`; label : the motion's label.
    """
    R_root, raw = raw_limb_poses(puppet, at, limbs, bend)
    l_hip, r_hip = at[limbs["l_hip"][0]], at[limbs["r_hip"][0]]
    # scale: human leg (hip-knee-ankle) to the puppet's
    knee_h, ankle_h = at[limbs["l_hip"][1]], at[limbs["l_hip"][2]]
    human_leg = np.median(np.linalg.norm(knee_h - l_hip, axis=1) + np.linalg.norm(ankle_h - knee_h, axis=1))
    k_hip = puppet.index("l_hip")
    knee = puppet.children(k_hip)[0]
    puppet_leg = np.linalg.norm(puppet.joints[knee].offset_m) + np.linalg.norm(puppet.joints[puppet.children(knee)[0]].offset_m)
    scale = puppet_leg / human_leg
    pelvis = 0.5 * (l_hip + r_hip) * scale
    if in_place:
        t = np.arange(len(pelvis))
        for axis in (0, 2):
            fit = np.polyfit(t, pelvis[:, axis], 1)
            pelvis[:, axis] -= np.polyval(fit, t)
    pelvis[:, 1] -= pelvis[:, 1].mean()
    poses = tuple(pose_from_angles(puppet, clip_to_limits(puppet, angles_from_pose(puppet, r))) for r in raw)
    return PuppetMotion(poses, R_root, pelvis, float(fps), tuple([None] * len(poses)), label)


def raw_limb_poses(puppet: Puppet, at, limbs, bend=None):
    """The torso frame and the unclipped limb poses (see :func:`motion_from_positions` for ``at``, ``limbs``).

    bend : optional mapping puppet limb joint -> ndarray, shape (F, 3): per frame the world direction in which
    the human's lower limb swings as its hinge bends (perpendicular to the upper limb). A source that knows it
    (DeepMimic's hinges) gives it; without it the bending plane is the plane of the upper and lower limb,
    falling back on the rest bending direction when the limb is nearly straight.

    Returns R_world_from_root : ndarray, shape (F, 3, 3), and a tuple of F :class:`Pose` whose limb
    directions in the root frame are the human's (their angles may lie outside the puppet's limits).
    """
    for name in limbs:
        puppet.index(name)
    l_hip, r_hip = at[limbs["l_hip"][0]], at[limbs["r_hip"][0]]
    l_sh, r_sh = at[limbs["l_shoulder"][0]], at[limbs["r_shoulder"][0]]
    up = _normalise(0.5 * (l_sh + r_sh) - 0.5 * (l_hip + r_hip))
    left = _normalise((l_hip - r_hip) + (l_sh - r_sh))
    left = _normalise(left - np.sum(left * up, axis=1, keepdims=True) * up)
    fwd = np.cross(left, up)
    R_root = np.stack([left, up, fwd], axis=2)  # world from root: columns are the root's axes

    n = len(l_hip)
    poses = []
    for f in range(n):
        R_local = np.tile(np.eye(3), (len(puppet.joints), 1, 1))
        hinge = np.zeros(len(puppet.joints))
        to_root = R_root[f].T
        for pj, (a, b, c) in limbs.items():
            i = puppet.index(pj)
            child = puppet.children(i)[0]
            upper = to_root @ (at[b][f] - at[a][f])
            lower = to_root @ (at[c][f] - at[b][f])
            c0 = puppet.joints[child].offset_m
            joint = puppet.joints[child]
            if joint.dof == "hinge" and puppet.children(child) and bend is not None and pj in bend:
                axis = joint.axis
                b0 = np.cross(axis, c0)
                u = upper / np.linalg.norm(upper)
                lo = lower / np.linalg.norm(lower)
                side = to_root @ bend[pj][f]
                side = _normalise(side - np.dot(side, u) * u)
                R_local[i] = _frame_from(upper, side) @ _frame_from(c0, b0).T
                # signed: a limb bent against its hinge (a hyperextended knee) gets a negative angle
                ang = float(np.arctan2(np.dot(lo, side), np.dot(lo, u)))
                hinge[child] = ang
                R_local[child] = matrix_from_axis_angle(axis, ang)
            elif joint.dof == "hinge" and puppet.children(child):
                axis = joint.axis
                b0 = np.cross(axis, c0)
                bend_ref = b0 / np.linalg.norm(b0)
                u = upper / np.linalg.norm(upper)
                lo = lower / np.linalg.norm(lower)
                perp = lo - np.dot(lo, u) * u
                # nearly straight: fall back on the rest bending direction so the twist stays defined
                fallback = np.array([0.0, 0.0, 1.0 if bend_ref[2] >= 0 else -1.0])
                perp = perp + 0.05 * fallback
                R_local[i] = _frame_from(upper, perp) @ _frame_from(c0, b0).T
                ang = float(np.arccos(np.clip(np.dot(u, lo), -1.0, 1.0)))
                hinge[child] = ang
                R_local[child] = matrix_from_axis_angle(axis, ang)
            else:
                R_local[i] = _frame_from(upper, np.array([0.0, 0.0, 1.0])) @ _frame_from(c0, np.array([0.0, 0.0, 1.0])).T
        poses.append(Pose(R_local, hinge))
    return R_root, tuple(poses)
