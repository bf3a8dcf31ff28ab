"""The puppet model: definition file, rotations, poses, forward kinematics and cameras."""

from .camera import Intrinsics, default_intrinsics
from .kinematics import Pose, Skeleton, angles_from_pose, joint_positions, marker_positions, pose_from_angles, rest_pose
from .views import Rig, View
from .puppet import (DEFAULT_MARKER_RADIUS_M, Joint, Puppet, check_marker, default_puppet, default_puppet_path,
                     load_puppet, puppet_from_dict, same_puppet)
from .puppet_writer import puppet_to_dict, save_puppet
from .pose_prior import PosePrior, default_pose_prior, load_pose_prior

__all__ = [
    "Rig", "View",
    "Intrinsics", "default_intrinsics",
    "Pose", "Skeleton", "angles_from_pose", "joint_positions", "marker_positions", "pose_from_angles", "rest_pose",
    "DEFAULT_MARKER_RADIUS_M", "Joint", "Puppet", "check_marker", "default_puppet", "default_puppet_path", "load_puppet",
    "puppet_from_dict", "same_puppet", "puppet_to_dict", "save_puppet",
    "PosePrior", "default_pose_prior", "load_pose_prior",
]
