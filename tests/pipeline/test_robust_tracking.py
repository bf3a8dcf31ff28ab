"""Tracking on the stress scenarios (small takes, seeds the benchmark does not use), a recording with a cut, and
bad frames and profiles."""

import numpy as np
import pytest

from puppetcam.bench.robust import learned_detectors, run_scenario
from puppetcam.markers import MarkerDetector, default_profile
from puppetcam.model import Skeleton
from puppetcam.pipeline import Tracker, replay
from puppetcam.synth.scenarios import SCENARIOS, get_scenario, render_scenario

FRAMES = 8


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_each_stress_scenario_is_tracked(puppet, name):
    scenario = SCENARIOS[name]
    tally = run_scenario(puppet, scenario, FRAMES, seed=500 + list(SCENARIOS).index(name)).summary()
    assert tally["recall"] >= 0.97, tally
    assert tally["wrong_joint"] == 0, tally
    assert tally["frames_solved"] == 1.0, tally
    if scenario.cameras >= 2:  # one camera: the depth of a limb is a mirror-image guess (reported apart)
        assert tally["median_error_pct_height"] <= 0.8 and tally["max_error_pct_height"] <= 5.0, tally


def _error_pct(puppet, fit, pose):
    sk = Skeleton(puppet)
    d = np.linalg.norm(sk.marker_positions(fit.result.pose.R_local) - sk.marker_positions(pose.R_local), axis=1)
    return 100 * d.mean() / puppet.height_m


def test_a_recording_cut_between_two_takes_loses_no_frame(puppet):
    """Two takes one after another, the cameras moved between them: the jump costs the tracker a cold solve,
    the rig it had estimated is dropped and learned again, and no frame fails."""
    first_cams, first = render_scenario(puppet, get_scenario("baseline"), 24, seed=61)
    second_cams, second = render_scenario(puppet, get_scenario("baseline", spread_deg=50.0,
                                                               elevation_deg=(25.0, 35.0)), 16, seed=62)
    assert not np.allclose(first_cams[1].world_view.t_cam_from_root, second_cams[1].world_view.t_cam_from_root)
    frames = list(first) + list(second)
    tracker = Tracker(puppet, [c.intrinsics for c in first_cams], learned_detectors(puppet, frames[0]),
                      lock_rig_after=10)
    errors, locked_before_cut = [], None
    for n, frame in enumerate(frames):
        fit = tracker.step(list(frame.images), index=n, time_s=n / 30)
        assert not fit.failed, (n, fit.reason)
        errors.append(_error_pct(puppet, fit, frame.pose))
        if n == 23:
            locked_before_cut = tracker.rig_locked
    assert locked_before_cut  # the rig of the first take had been estimated and locked
    assert np.median(errors[24:]) < 0.6 and max(errors) < 3.0, errors


@pytest.fixture(scope="module")
def take(puppet):
    cams, stream = render_scenario(puppet, get_scenario("baseline"), 12, seed=63)
    return [c.intrinsics for c in cams], list(stream)


def test_bad_frames_are_sat_out_and_the_take_goes_on(puppet, take):
    """A frame of the wrong size, an all-black one, one of pure marker colour, one that is not an image: the
    camera sits the frame out with a note (or the frame fails, saying why), nothing raises, and the frames after
    it are tracked again."""
    cams, frames = take
    tracker = Tracker(puppet, cams, MarkerDetector(default_profile(puppet), puppet.marker_names))
    orange = np.zeros((480, 640, 3), np.uint8)
    orange[:] = (0, 77, 255)  # the pelvis marker's colour over the whole frame
    bad = {3: (np.zeros((240, 320, 3), np.uint8), "240"), 5: (np.zeros((480, 640, 3), np.uint8), None),
           7: (orange, None), 9: ("not an image", "numpy array")}
    for n, frame in enumerate(frames):
        images = list(frame.images)
        if n in bad:
            images[1] = bad[n][0]
        fit = tracker.step(images, index=n)
        if n in bad:
            note = bad[n][1]
            if note is not None:
                assert any(note in text and text.startswith("cam 1") for text in fit.notes), fit.notes
            assert np.isnan(fit.points_px[1]).all()
        else:
            assert not fit.failed, (n, fit.reason)
    # one camera all black (or all orange) still leaves the other: frames with a bad image solve or fail cleanly
    black = tracker.step([np.zeros((480, 640, 3), np.uint8)] * 2, index=99)
    assert black.failed and "no marker" in black.reason


def test_profiles_must_match_the_cameras_and_the_puppet(puppet, tmp_path, take):
    from puppetcam.markers import profile_from_colours
    from puppetcam.synth.scenarios import write_scenario_session

    folder = write_scenario_session(tmp_path / "take", puppet, get_scenario("baseline"), 6, seed=64)
    profile = default_profile(puppet)
    with pytest.raises(ValueError, match="3 colour profiles for 2 cameras"):
        replay([folder], puppet, profile=[profile] * 3)
    other = profile_from_colours({"tail": "#ff0000", **{puppet.joints[i].name: puppet.joints[i].colour_hex
                                                        for i in puppet.marker_joints}})
    with pytest.raises(ValueError, match="camera 1 is not for puppet"):
        replay([folder], puppet, profile=[profile, other])
    with pytest.raises(ValueError, match="got 2 detectors for 3 cameras"):
        Tracker(puppet, take[0] + take[0][:1], [MarkerDetector(profile, puppet.marker_names)] * 2)


def test_per_camera_profiles_are_used_and_kept_in_the_project(puppet, tmp_path):
    from puppetcam.pipeline.outputs import write_outputs
    from puppetcam.markers.profile import profile_document
    from puppetcam.project import load_project
    from puppetcam.synth.scenarios import write_scenario_session

    folder = write_scenario_session(tmp_path / "take", puppet, get_scenario("baseline"), 6, seed=65)
    base = default_profile(puppet)
    cam1 = base.with_hues([c.hue_deg + 2.0 for c in base.colours])
    report = replay([folder], puppet, profile=[None, cam1], keys="every")
    assert report.profiles == (None, cam1) and report.failed_frames == 0
    paths = write_outputs(report, tmp_path / "out")
    project = load_project(paths["project"])
    assert project.colour_profile is None and set(project.camera_colour_profiles) == {"cam1"}
    assert profile_document(project.profile_for("cam1")) == profile_document(cam1)
    assert project.profile_for("cam0") is None


def test_a_scenario_session_from_the_command_line_replays(puppet, tmp_path, capsys):
    from puppetcam.cli import main

    assert main(["synth", "--scenario", "hidden_torso", "--frames", "4", "--out", str(tmp_path / "s")]) == 0
    report = replay([tmp_path / "s"], puppet, keys="every")
    assert report.frames == 4 and len(report.cameras) == 3 and report.failed_frames == 0
    assert main(["synth", "--scenario", "nope", "--out", str(tmp_path / "t")]) == 2
    assert "unknown scenario 'nope'" in capsys.readouterr().err
