import math

import numpy as np

from puppetcam.model import Skeleton, angles_from_pose, pose_from_angles, rest_pose
from puppetcam.synth.problems import random_pose


def test_rest_pose_positions_are_summed_offsets(puppet):
    sk = Skeleton(puppet)
    _, origin = sk.forward(rest_pose(puppet).R_local)
    for i, j in enumerate(puppet.joints):
        expected = np.zeros(3)
        k = i
        while k > 0:
            expected += puppet.joints[k].offset_m
            k = puppet.joints[k].parent
        np.testing.assert_allclose(origin[i], expected, atol=1e-15)


def test_elbow_bend_moves_only_the_wrist_forward(puppet):
    angles = np.zeros(puppet.n_internal)
    sk = Skeleton(puppet)
    elbow_col = int(np.flatnonzero(sk.dof_joint == puppet.index("l_elbow"))[0])
    angles[elbow_col] = math.radians(90)
    pose = pose_from_angles(puppet, angles)
    P0 = sk.marker_positions(rest_pose(puppet).R_local)
    P1 = sk.marker_positions(pose.R_local)
    moved = np.flatnonzero(np.linalg.norm(P1 - P0, axis=1) > 1e-12)
    assert [puppet.marker_names[m] for m in moved] == ["l_wrist"]
    w = puppet.marker_names.index("l_wrist")
    e = puppet.marker_names.index("l_elbow")
    forearm = P1[w] - P1[e]
    # the elbow bends the forearm forward (+z), keeping its length
    np.testing.assert_allclose(forearm, [0.0, 0.0, 0.048], atol=1e-12)


def test_angles_round_trip(puppet, rng):
    for _ in range(20):
        pose = random_pose(puppet, rng)
        back = pose_from_angles(puppet, angles_from_pose(puppet, pose))
        np.testing.assert_allclose(back.R_local, pose.R_local, atol=1e-10)


def test_marker_jacobian_matches_finite_differences(puppet, rng):
    sk = Skeleton(puppet)
    pose = random_pose(puppet, rng)
    R_world, origin = sk.forward(pose.R_local)
    J = sk.marker_jacobian(R_world, origin)  # (M, D, 3)
    h = 1e-6
    for d, (joint, axis) in enumerate(zip(sk.dof_joint, sk.dof_axis)):
        plus, minus = np.array(pose.R_local), np.array(pose.R_local)
        from puppetcam.model.rotations import matrix_from_axis_angle
        plus[joint] = pose.R_local[joint] @ matrix_from_axis_angle(axis, h)
        minus[joint] = pose.R_local[joint] @ matrix_from_axis_angle(axis, -h)
        numeric = (sk.marker_positions(plus) - sk.marker_positions(minus)) / (2 * h)
        np.testing.assert_allclose(J[:, d], numeric, atol=1e-8)
