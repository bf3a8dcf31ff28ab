"""Synthetic keys for the timeline tests (seeded random poses of the bundled puppet)."""

import numpy as np

from puppetcam.model.rotations import matrix_from_axis_angle
from puppetcam.synth.problems import random_pose
from puppetcam.timeline import Timeline, keyframe_from_pose


def random_key(puppet, rng, time_s, interpolation="smooth"):
    axis = rng.normal(size=3)
    R_root = matrix_from_axis_angle(axis / np.linalg.norm(axis), rng.uniform(0, np.pi))
    return keyframe_from_pose(time_s, random_pose(puppet, rng, scale=0.8), R_world_from_root=R_root,
                              t_world_from_root=rng.normal(0, 0.2, 3), interpolation=interpolation,
                              source_frames=(int(time_s * 30),), rms_px=float(rng.uniform(0.1, 1.0)),
                              joint_std_deg=rng.uniform(0, 3, len(puppet.joints)))


def random_timeline(puppet, rng, times=(0.0, 0.5, 1.25, 2.0, 3.0), modes=None):
    modes = modes or ["smooth", "linear", "stepped", "smooth", "linear"]
    return Timeline(puppet, [random_key(puppet, rng, t, modes[i % len(modes)]) for i, t in enumerate(times)])


def angle_between(Ra, Rb):
    c = (np.trace(Ra.T @ Rb) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))
