"""A synthetic animation for the exporter tests, and puppetcam's own forward kinematics to compare against."""

import numpy as np

from puppetcam.model.rotations import matrix_from_axis_angle
from puppetcam.synth.problems import random_pose
from puppetcam.timeline import Timeline, keyframe_from_pose


def export_timeline(puppet, rng, modes=("smooth", "linear", "stepped", "smooth", "smooth")):
    """Five keys over 2 s, the figure walking forward and turning about the vertical; big joint rotations."""
    keys = []
    for n, mode in enumerate(modes):
        yaw = matrix_from_axis_angle(np.array([0.0, 1.0, 0.0]), 0.9 * n - 1.0)
        tilt = matrix_from_axis_angle(np.array([1.0, 0.0, 0.0]), 0.3 * np.sin(n))
        keys.append(keyframe_from_pose(0.5 * n, random_pose(puppet, rng), R_world_from_root=yaw @ tilt,
                                       t_world_from_root=[0.05 * n, 0.16 + 0.01 * n, 0.1 * n], interpolation=mode))
    return Timeline(puppet, keys)


def fk_world_positions(puppet, samples, scale=1.0):
    """(F, N, 3) joint positions in the world frame, scaled."""
    return samples.joint_world(puppet, scale=scale)[1]
