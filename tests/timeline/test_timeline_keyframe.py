from types import SimpleNamespace

import numpy as np
import pytest

from puppetcam.model import Skeleton, View
from puppetcam.model.rotations import matrix_from_axis_angle
from puppetcam.synth.problems import look_at, random_pose
from puppetcam.timeline import Timeline, keyframe_from_solve


def test_key_from_a_solve_places_the_root_in_the_y_up_world(puppet, rng):
    pose = random_pose(puppet, rng)
    # the figure 1 m in front of a level camera, turned 30 degrees about the vertical
    cam = look_at([0.0, 0.1, 1.0], [0.0, 0.1, 0.0])
    R_turn = matrix_from_axis_angle(np.array([0.0, 1.0, 0.0]), np.radians(30))
    view = View(cam.R_cam_from_root @ R_turn, cam.t_cam_from_root)
    result = SimpleNamespace(pose=pose, views=(view, None), rms_px=0.4, message="ok",
                             joint_std_deg=np.linspace(0, 2, len(puppet.joints)))
    key = keyframe_from_solve(2.5, result, source_frames=(75, 75))
    assert key.rms_px == 0.4 and key.source_frames == (75, 75) and key.joint_std_deg[-1] == 2.0
    s = Timeline(puppet, [key]).evaluate([2.5])
    _, p_world = s.joint_world(puppet)
    # the world is the camera frame with y up: joints in the camera frame, y and z flipped
    p_root = Skeleton(puppet).forward(pose.R_local)[1]
    p_cam = p_root @ view.R_cam_from_root.T + view.t_cam_from_root
    assert np.allclose(p_world[0], p_cam * [1, -1, -1], atol=1e-12)
    head, pelvis = puppet.index("head"), 0
    assert p_world[0, head, 1] > p_world[0, pelvis, 1]  # upright
    with pytest.raises(ValueError, match="reference_camera"):
        keyframe_from_solve(0.0, result, reference_camera=1)
