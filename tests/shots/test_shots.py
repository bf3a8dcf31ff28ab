"""Shot sets of one held pose: values checked when made, solved together, the held-pose check."""

import numpy as np
import pytest

import puppetcam
from puppetcam.model.kinematics import Skeleton, pose_from_angles
from puppetcam.shots import MAX_IMAGE_BYTES, FrameSource, Shot, ShotSet, solve_shots
from puppetcam.synth.motion import key_poses
from puppetcam.synth.problems import pinhole
from puppetcam.synth.shots import move_limb, orbit_shots, render_shots, turntable_shots

PUPPET = puppetcam.default_puppet()
SKEL = Skeleton(PUPPET)


def _errors_pct(result, pose):
    P = SKEL.marker_positions(result.pose.R_local)
    return np.linalg.norm(P - SKEL.marker_positions(pose.R_local), axis=1) / PUPPET.height_m * 100.0


@pytest.mark.parametrize("make", [orbit_shots, turntable_shots])
@pytest.mark.parametrize("spacing", [45.0, 90.0])
def test_two_shots_30_degrees_apart_give_the_right_pose_first_time(make, spacing):
    medians = []
    for seed in range(8):
        s = make(PUPPET, np.random.default_rng(seed), n_shots=2, spacing_deg=spacing, noise_px=0.5)
        out = solve_shots(PUPPET, s.shot_set)
        assert out and not out.single_view and len(out.result.views) == 2
        e = _errors_pct(out.result, s.pose)
        assert e.max() < 5.0, (seed, e.max())
        medians.append(np.median(e))
    assert np.median(medians) <= 0.4


def test_three_shots_are_better_than_two():
    two, three = [], []
    for seed in range(10):
        s3 = orbit_shots(PUPPET, np.random.default_rng(seed), n_shots=3, spacing_deg=45.0)
        s2 = ShotSet(s3.shot_set.shots[:2])
        two.append(np.median(_errors_pct(solve_shots(PUPPET, s2).result, s3.pose)))
        three.append(np.median(_errors_pct(solve_shots(PUPPET, s3.shot_set).result, s3.pose)))
    assert np.median(three) < np.median(two)


def test_held_poses_are_not_flagged():
    for seed in range(10):
        s = orbit_shots(PUPPET, np.random.default_rng(seed), n_shots=3, spacing_deg=45.0)
        out = solve_shots(PUPPET, s.shot_set)
        assert out.held is not None and out.held.held and out.moved == (), (seed, out.message)
        assert "held" in out.message
        assert out.held.excess.shape == (3, len(PUPPET.marker_names))


def test_a_moved_limb_is_reported_by_name():
    rng = np.random.default_rng(7)
    s = orbit_shots(PUPPET, rng, n_shots=3, spacing_deg=45.0)
    moved, joint, markers = move_limb(PUPPET, s.pose, rng, fraction=0.10, joint="l_elbow")
    assert joint == "l_elbow" and markers == ("l_wrist",)
    # shots 1 and 2 of the held pose, shot 3 after the wrist moved
    cam = s.cameras[2]
    from puppetcam.synth.problems import project_points
    pts = project_points(PUPPET, moved, [s.views[2]], [cam])[0] + rng.normal(0, 0.5, (15, 2))
    shots = ShotSet(s.shot_set.shots[:2] + (Shot(pts, "cam0", cam),))
    out = solve_shots(PUPPET, shots)
    assert out.moved, out.message
    named = {j for m in out.moved for j in m.joints}
    assert "l_wrist" in named
    assert any(2 in m.shots for m in out.moved)
    assert "the puppet moved between shots" in out.message and "l_wrist" in out.message


def test_moves_of_ten_percent_are_mostly_caught():
    caught = 0
    for seed in range(10):
        s = orbit_shots(PUPPET, np.random.default_rng(seed), n_shots=3, spacing_deg=45.0, move_fraction=0.10)
        out = solve_shots(PUPPET, s.shot_set)
        caught += (not out) or bool({j for m in out.moved for j in m.joints} & set(s.moved_markers))
    assert caught >= 9


def test_a_shot_set_of_one_is_solved_as_one_view_and_says_so():
    s = orbit_shots(PUPPET, np.random.default_rng(2), n_shots=1)
    out = solve_shots(PUPPET, s.shot_set)
    assert out.single_view and out.held is None and out.moved == ()
    assert "one shot" in out.message and "one shot" in out.result.message
    assert len(out.result.hypotheses) >= 1


def test_rendered_shots_detect_and_solve():
    from puppetcam.markers.detector import MarkerDetector
    from puppetcam.markers.profile import default_profile

    rng = np.random.default_rng(4)
    s = orbit_shots(PUPPET, rng, n_shots=2, spacing_deg=60.0, pose=pose_from_angles(PUPPET, key_poses(PUPPET, rng, 1)[0]))
    images, _ = render_shots(PUPPET, s, rng)
    detector = MarkerDetector(default_profile(PUPPET), PUPPET.marker_names)
    shots = ShotSet(tuple(sh.replace(points_px=detector.detect(img).points_px) for sh, img in zip(s.shot_set, images)))
    out = solve_shots(PUPPET, shots)
    assert out, out.message
    assert np.median(_errors_pct(out.result, s.pose)) < 2.0


# --- bad input ------------------------------------------------------------------------------------------------------

def _shot(M=15, cam="cam0", size=(640, 480), **kw):
    pts = np.random.default_rng(0).uniform(100, 300, (M, 2))
    return Shot(pts, cam, pinhole(*size), **kw)


def test_shots_of_different_puppets_are_refused_naming_the_shot():
    with pytest.raises(ValueError, match="shot 2: points_px has 12 markers but shot 1 has 15"):
        ShotSet((_shot(), _shot(M=12)))


def test_a_solve_with_another_puppets_shots_is_refused():
    with pytest.raises(ValueError, match="shots of another puppet"):
        solve_shots(PUPPET, ShotSet((_shot(M=12), _shot(M=12))))


def test_one_camera_with_two_image_sizes_is_refused():
    with pytest.raises(ValueError, match=r"shot 3: intrinsics of camera 'cam0' are for a 1280x720 image but shot 1"):
        ShotSet((_shot(), _shot(cam="cam1", size=(1280, 720)), _shot(size=(1280, 720))))


def test_a_shot_with_no_markers_is_refused():
    empty = Shot(np.full((15, 2), np.nan), "cam0", pinhole())
    with pytest.raises(ValueError, match="shot 2: points_px has no marker"):
        ShotSet((_shot(), empty))


@pytest.mark.parametrize("bad, match", [
    ((), "1 to 16 shots"), (("x",), "shot 1: must be a Shot"),
])
def test_shot_set_size_and_kind(bad, match):
    with pytest.raises(ValueError, match=match):
        ShotSet(bad)
    with pytest.raises(ValueError, match="1 to 16 shots"):
        ShotSet((_shot(),) * 17)


@pytest.mark.parametrize("kwargs, match", [
    ({"path": "a.avi", "frame": -1}, "frame must be an integer"),
    ({"path": "a.avi", "frame": True}, "frame must be an integer"),
    ({}, "not neither"),
    ({"path": "a.avi", "image": b"\x89PNG\r\n\x1a\n"}, "not both"),
    ({"image": b"GIF89a"}, "PNG or JPEG"),
    ({"image": b"\x89PNG\r\n\x1a\n" + bytes(MAX_IMAGE_BYTES)}, "more than"),
])
def test_frame_sources_are_checked(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FrameSource(**kwargs)


def test_shot_points_are_checked():
    with pytest.raises(ValueError, match=r"points_px must have shape \(M, 2\)"):
        Shot(np.zeros((15, 3)), "cam0", pinhole())
    with pytest.raises(ValueError, match="finite"):
        Shot(np.full((15, 2), np.inf), "cam0", pinhole())
    with pytest.raises(ValueError, match="camera_id"):
        Shot(np.zeros((15, 2)), "", pinhole())
    half = np.zeros((15, 2))
    half[3, 0] = np.nan
    assert np.isnan(Shot(half, "cam0", pinhole()).points_px[3]).all()


def test_shot_sets_compare_by_value():
    a = ShotSet((_shot(source=FrameSource("a.avi", 3)),))
    b = ShotSet((_shot(source=FrameSource("a.avi", 3)),))
    assert a == b and a != ShotSet((_shot(source=FrameSource("a.avi", 4)),))
    assert len(a.adding(_shot())) == 2 and a.adding(_shot()).without(1) == a


def test_a_move_with_the_marker_missing_in_one_shot_names_shots_that_saw_it():
    for seed in range(6):
        s = orbit_shots(PUPPET, np.random.default_rng(seed), n_shots=3, spacing_deg=45.0, move_fraction=0.10)
        row = PUPPET.marker_names.index(s.moved_markers[-1])
        pts = s.shot_set[0].points_px.copy()
        pts[row] = np.nan
        shots = ShotSet((s.shot_set[0].replace(points_px=pts),) + s.shot_set.shots[1:])
        out = solve_shots(PUPPET, shots)
        for m in out.moved:
            for j in m.joints:
                r = PUPPET.marker_names.index(j)
                assert all(np.isfinite(shots[k].points_px[r, 0]) for k in m.shots), (seed, m)


@pytest.mark.parametrize("make", [orbit_shots, turntable_shots])
@pytest.mark.parametrize("n_shots", [3, 4])
def test_a_move_is_placed_between_the_shots_it_happened_between(make, n_shots):
    # every shot explains a moved marker better alone; the one that explains it worst is not the one that moved
    for seed in range(300, 310):
        s = make(PUPPET, np.random.default_rng(seed), n_shots=n_shots, spacing_deg=45.0, move_fraction=0.10)
        out = solve_shots(PUPPET, s.shot_set)
        assert out.moved, (seed, out.message)
        for m in out.moved:
            assert m.shots[0] < s.moved_before <= m.shots[1], (seed, s.moved_before, out.message)


@pytest.mark.parametrize("seed", [1, 3])
def test_rendered_moves_name_the_right_pair(seed):
    # `puppetcam synth --shots 3 --move 0.12 --seed 1` and 3 named shots 1 and 2 for a move before shot 3
    from puppetcam.markers.detector import MarkerDetector
    from puppetcam.markers.profile import default_profile

    rng = np.random.default_rng(seed)
    s = orbit_shots(PUPPET, rng, n_shots=3, spacing_deg=45.0, move_fraction=0.12,
                    pose=pose_from_angles(PUPPET, key_poses(PUPPET, rng, 1)[0]))
    images, _ = render_shots(PUPPET, s, rng)
    detector = MarkerDetector(default_profile(PUPPET), PUPPET.marker_names)
    shots = ShotSet(tuple(sh.replace(points_px=detector.detect(im).points_px) for sh, im in zip(s.shot_set, images)))
    out = solve_shots(PUPPET, shots)
    assert s.moved_before == 2 and out.moved
    assert [m.shots for m in out.moved] == [(1, 2)], out.message
    assert set(out.moved[0].joints) & set(s.moved_markers) and out.moved[0].joints[0] in s.moved_markers
