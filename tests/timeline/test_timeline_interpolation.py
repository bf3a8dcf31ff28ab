import numpy as np
import pytest

from puppetcam.model.kinematics import pose_from_angles
from puppetcam.model.rotations import matrix_from_axis_angle, matrix_from_euler
from puppetcam.timeline import Timeline, keyframe_from_pose
from timeline_helpers import angle_between, random_timeline


def _two_keys(puppet, mode, angle_deg=120.0):
    n = puppet.n_internal
    a = np.zeros(n)
    b = np.zeros(n)
    b[:3] = np.radians([40.0, -70.0, 20.0])  # l_shoulder (ZXY)
    b[3] = np.radians(100.0)  # l_elbow hinge
    R0 = np.eye(3)
    R1 = matrix_from_axis_angle(np.array([0.0, 1.0, 0.0]), np.radians(angle_deg))
    k0 = keyframe_from_pose(1.0, pose_from_angles(puppet, a), R_world_from_root=R0, t_world_from_root=[0, 0, 0],
                            interpolation=mode)
    k1 = keyframe_from_pose(3.0, pose_from_angles(puppet, b), R_world_from_root=R1, t_world_from_root=[1, 2, 3],
                            interpolation=mode)
    return Timeline(puppet, [k1, k0])  # unsorted on purpose


@pytest.mark.parametrize("mode", ["linear", "smooth"])
def test_midpoint_is_the_slerp_midpoint(puppet, mode):
    tl = _two_keys(puppet, mode)
    pose, R_root, t_root = tl.pose_at(2.0)
    # root: halfway along the 120 degree turn about y, not a blend of matrices or Euler angles
    assert np.allclose(R_root, matrix_from_axis_angle(np.array([0.0, 1.0, 0.0]), np.radians(60.0)), atol=1e-12)
    assert np.allclose(t_root, [0.5, 1.0, 1.5], atol=1e-12)
    # ball joint: equal geodesic distance to both keys, half the total
    R_a, R_b = tl[0].pose.R_local[3], tl[1].pose.R_local[3]
    total = angle_between(R_a, R_b)
    assert angle_between(R_a, pose.R_local[3]) == pytest.approx(total / 2, abs=1e-9)
    assert angle_between(pose.R_local[3], R_b) == pytest.approx(total / 2, abs=1e-9)
    # hinge: its angle halfway and its rotation about its own axis
    i = puppet.index("l_elbow")
    assert pose.hinge_angle[i] == pytest.approx(np.radians(50.0))
    assert np.allclose(pose.R_local[i], matrix_from_axis_angle(puppet.joints[i].axis, np.radians(50.0)), atol=1e-12)


def test_euler_blending_would_differ(puppet):
    """The slerp midpoint is not the Euler-angle midpoint for a multi-axis turn: the test above can fail."""
    tl = _two_keys(puppet, "linear")
    pose, _, _ = tl.pose_at(2.0)
    euler_mid = matrix_from_euler("ZXY", np.radians([20.0, -35.0, 10.0]))
    assert angle_between(pose.R_local[3], euler_mid) > np.radians(0.5)


def test_stepped_holds_until_the_next_key(puppet, rng):
    tl = random_timeline(puppet, rng, times=(0.0, 1.0, 2.0), modes=["stepped"])
    s = tl.evaluate(np.linspace(0.0, 1.0 - 1e-9, 17))
    assert np.array_equal(s.q_wxyz, np.broadcast_to(tl[0].q_wxyz, s.q_wxyz.shape))
    assert np.array_equal(s.root_t_m, np.broadcast_to(tl[0].root_t_m, s.root_t_m.shape))
    at_next = tl.evaluate([1.0])
    assert np.array_equal(at_next.q_wxyz[0], tl[1].q_wxyz)


def test_outside_the_keys_holds_the_ends(puppet, rng):
    tl = random_timeline(puppet, rng)
    s = tl.evaluate([-1.0, 99.0])
    assert np.array_equal(s.q_wxyz[0], tl[0].q_wxyz) and np.array_equal(s.q_wxyz[1], tl[-1].q_wxyz)


def test_smooth_passes_through_every_key_with_continuous_velocity(puppet, rng):
    tl = random_timeline(puppet, rng, times=(0.0, 0.4, 1.0, 1.5, 2.5), modes=["smooth"])
    s = tl.evaluate(tl.times)
    for f, key in enumerate(tl.keys):
        assert np.array_equal(s.q_wxyz[f], key.q_wxyz) and np.array_equal(s.root_t_m[f], key.root_t_m)
    # just either side of an interior key the curve is close to the key and moves at the same rate on both sides
    h = 1e-4
    for key in tl.keys[1:-1]:
        t = key.time_s
        w = tl.evaluate([t - h, t, t + h])
        R = w.R_world_from_root
        assert angle_between(R[0], R[1]) < 1e-2
        assert angle_between(R[0], R[1]) == pytest.approx(angle_between(R[1], R[2]), rel=1e-2, abs=1e-9)
        v_left, v_right = (w.root_t_m[1] - w.root_t_m[0]) / h, (w.root_t_m[2] - w.root_t_m[1]) / h
        assert np.allclose(v_left, v_right, rtol=1e-2, atol=1e-3)
    # unit quaternions everywhere in between
    dense = tl.sample(120)
    assert np.abs(np.linalg.norm(dense.q_wxyz, axis=-1) - 1).max() < 1e-12


def test_smooth_between_two_keys_is_the_geodesic(puppet):
    lin, smooth = _two_keys(puppet, "linear"), _two_keys(puppet, "smooth")
    t = np.linspace(1.0, 3.0, 9)
    a, b = lin.evaluate(t), smooth.evaluate(t)
    # same path (great circle) on the rotation group; only the timing along it may differ
    for f in range(len(t)):
        R = b.R_world_from_root[f]
        assert abs(R[1, 0]) < 1e-12 and abs(R[1, 2]) < 1e-12  # still a rotation about y
    assert np.allclose(a.R_world_from_root[[0, -1]], b.R_world_from_root[[0, -1]])


def test_sampling_at_any_fps(puppet, rng):
    tl = random_timeline(puppet, rng, times=(0.0, 1.0, 2.0))
    for fps, n in ((24, 49), (30, 61), (7.5, 16)):
        s = tl.sample(fps)
        assert len(s) == n and s.fps == fps
        assert s.times[-1] == pytest.approx(2.0)
        assert s.q_wxyz.shape == (n, len(puppet.joints), 4) and s.R_local.shape == (n, len(puppet.joints), 3, 3)
    with pytest.raises(ValueError, match="fps"):
        tl.sample(0)
    with pytest.raises(ValueError, match="no keys"):
        Timeline(puppet).sample(30)
