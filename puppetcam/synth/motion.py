"""Puppet motions for the renderer: a pose and a root placement per frame, plus the animator's hand.

Two sources: :func:`keyframe_motion` (held poses with short eased moves between them, the way an animator
keyframes with a puppet: the hand comes in for each move and leaves for each hold) and
:func:`puppetcam.synth.retarget.retarget_bvh` (continuous motion capture).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.kinematics import Skeleton, angles_from_pose, pose_from_angles, rest_pose
from ..model.puppet import Puppet
from ..model.rotations import matrix_from_axis_angle
from .render import Hand


@dataclass(frozen=True)
class PuppetMotion:
    """poses : tuple of F Pose; R_world_from_root : (F, 3, 3); t_world_from_root : (F, 3) metres; fps;
    hands : tuple of F (Hand or None) in the root frame; label : where it came from."""

    poses: tuple
    R_world_from_root: np.ndarray
    t_world_from_root: np.ndarray
    fps: float
    hands: tuple
    label: str = ""

    @property
    def frames(self):
        return len(self.poses)


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def clip_to_limits(puppet: Puppet, angles):
    """The DOF vector with every angle clipped into its joint's limits."""
    lo = np.concatenate([j.limits[:, 0] for j in puppet.joints if j.n_dof])
    hi = np.concatenate([j.limits[:, 1] for j in puppet.joints if j.n_dof])
    return np.clip(angles, lo, hi)


def key_poses(puppet: Puppet, rng, count, *, scale=0.55):
    """``count`` DOF vectors: the rest pose, then random poses within limits shrunk to ``scale`` about the
    middle of each range, blended halfway to rest so that figures stay readable."""
    from .problems import random_pose

    rest = angles_from_pose(puppet, rest_pose(puppet))
    out = [rest]
    for _ in range(count - 1):
        a = angles_from_pose(puppet, random_pose(puppet, rng, scale=scale))
        out.append(clip_to_limits(puppet, 0.5 * (a + rest)))
    return out


def keyframe_motion(puppet: Puppet, rng, *, keys=5, hold_s=0.5, move_s=0.35, fps=30.0, hand=True):
    """Held poses with eased moves between them. The root stands at the world origin turning a little
    between holds; with ``hand`` a hand reaches in to the moving wrist or ankle during each move and
    withdraws to the side during holds."""
    angles = key_poses(puppet, rng, keys)
    yaw = np.radians(rng.uniform(-25, 25, keys))
    hold_n, move_n = int(round(hold_s * fps)), int(round(move_s * fps))
    skel = Skeleton(puppet)
    grab = [puppet.index(n) for n in ("l_wrist", "r_wrist", "l_ankle", "r_ankle") if n in puppet.joint_names] or [0]
    poses, Rs, hands = [], [], []
    away = np.array([0.35, 0.1, 0.25])
    for k in range(keys):
        for _ in range(hold_n):
            poses.append(pose_from_angles(puppet, angles[k]))
            Rs.append(matrix_from_axis_angle(np.array([0.0, 1.0, 0.0]), yaw[k]))
            hands.append(None)
        if k + 1 == keys:
            break
        target_joint = grab[int(rng.integers(len(grab)))]
        for f in range(move_n):
            s = _smoothstep((f + 1) / (move_n + 1))
            a = (1 - s) * angles[k] + s * angles[k + 1]
            pose = pose_from_angles(puppet, a)
            poses.append(pose)
            Rs.append(matrix_from_axis_angle(np.array([0.0, 1.0, 0.0]), (1 - s) * yaw[k] + s * yaw[k + 1]))
            if hand:
                joint = skel.forward(pose.R_local)[1][target_joint]
                reach = np.sin(np.pi * (f + 1) / (move_n + 1))  # comes in, then leaves
                centre = joint + np.array([0.06, 0.02, 0.05]) + (1 - reach) * away
                R = matrix_from_axis_angle(np.array([0.0, 1.0, 0.0]), np.radians(200.0))
                hands.append(Hand(centre, R))
            else:
                hands.append(None)
    n = len(poses)
    return PuppetMotion(tuple(poses), np.array(Rs), np.zeros((n, 3)), float(fps), tuple(hands), "keyframes")
