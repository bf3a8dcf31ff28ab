"""The puppet model: definition file, rotations, poses, forward kinematics and cameras."""

from .camera import Intrinsics, default_intrinsics
from .kinematics import Pose, Skeleton, angles_from_pose, joint_positions, marker_positions, pose_from_angles, rest_pose
from .views import Rig, View
from .puppet import Joint, Puppet, default_puppet, default_puppet_path, load_puppet, puppet_from_dict
from .pose_prior import PosePrior, default_pose_prior, load_pose_prior

__all__ = [
    "Rig", "View",
    "Intrinsics", "default_intrinsics",
    "Pose", "Skeleton", "angles_from_pose", "joint_positions", "marker_positions", "pose_from_angles", "rest_pose",
    "Joint", "Puppet", "default_puppet", "default_puppet_path", "load_puppet", "puppet_from_dict",
    "PosePrior", "default_pose_prior", "load_pose_prior",
]
