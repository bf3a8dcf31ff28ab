"""A synthetic project for the project-file tests."""

import numpy as np

from puppetcam.markers import default_profile
from puppetcam.model.rotations import matrix_from_axis_angle
from puppetcam.project import CameraEntry, Project, SourceEntry
from puppetcam.synth.problems import pinhole, random_pose
from puppetcam.timeline import Timeline, keyframe_from_pose


def sample_project(puppet, rng, n_keys=6):
    modes = ["smooth", "linear", "stepped"]
    keys = []
    for n in range(n_keys):
        axis = rng.normal(size=3)
        keys.append(keyframe_from_pose(
            0.4 * n, random_pose(puppet, rng), R_world_from_root=matrix_from_axis_angle(axis / np.linalg.norm(axis), 1.0),
            t_world_from_root=rng.normal(0, 0.3, 3), interpolation=modes[n % 3], source_frames=(12 * n, 12 * n + 1),
            rms_px=float(rng.uniform(0.1, 2.0)) if n % 2 else float("nan"),
            joint_std_deg=rng.uniform(0, 4, len(puppet.joints)) if n % 3 else None))
    keys[2] = keys[2].replace(review="markers missing in cam1: l_wrist")
    R = matrix_from_axis_angle(np.array([0.0, 1.0, 0.0]), 0.7)
    cams = [CameraEntry("cam0", pinhole(640, 480, 610.0), calibration_file="/abs/calib/cam0.yaml"),
            CameraEntry("cam1", pinhole(1280, 720, 900.0), R, np.array([0.4, 0.0, 0.1]))]
    return Project.for_puppet(puppet, name="walk test", cameras=cams, rig_reference="cam0",
                              sources=[SourceEntry("session", "recordings/take1/session.json"),
                                       SourceEntry("video", "/abs/cam1.mp4", "cam1")],
                              timeline=Timeline(puppet, keys), fps=24.0,
                              colour_profile=default_profile(puppet, saturation_min=0.4))
