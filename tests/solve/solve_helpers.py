"""Shared checks for solver tests."""

import numpy as np

from puppetcam.model import Skeleton


def joint_error_pct(puppet, pose_a, pose_b):
    """Mean 3D marker distance between two poses in the root frame, % of figure height."""
    sk = Skeleton(puppet)
    d = np.linalg.norm(sk.marker_positions(pose_a.R_local) - sk.marker_positions(pose_b.R_local), axis=1)
    return 100.0 * d.mean() / puppet.height_m


def max_error_pct(puppet, pose_a, pose_b):
    sk = Skeleton(puppet)
    d = np.linalg.norm(sk.marker_positions(pose_a.R_local) - sk.marker_positions(pose_b.R_local), axis=1)
    return 100.0 * d.max() / puppet.height_m
