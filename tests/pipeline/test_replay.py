"""Replay of a recorded (synthetic) session: keys from holds, accuracy against ground truth, bad input."""

import json
import shutil

import cv2
import numpy as np
import pytest

from pipeline_helpers import FPS, HOLD_S, KEYS, MOVE_S
from puppetcam.capture import CaptureError, load_session
from puppetcam.cli import main
from puppetcam.markers.detector import MarkerDetector
from puppetcam.markers.profile import default_profile
from puppetcam.model import Skeleton, default_puppet, pose_from_angles
from puppetcam.pipeline import Tracker, open_sources, replay
from puppetcam.synth.session import load_truth


@pytest.fixture(scope="module")
def puppet():
    return default_puppet()


def test_one_key_per_hold_timed_in_the_hold(puppet, held_session):
    report = replay([held_session], puppet, keys="holds")
    assert report.frames == round(KEYS * HOLD_S * FPS + (KEYS - 1) * MOVE_S * FPS)
    assert report.failed_frames == 0
    assert len(report.timeline) == KEYS
    period = HOLD_S + MOVE_S
    for k, t in enumerate(report.timeline.times):
        assert k * period <= t <= k * period + HOLD_S  # inside its hold
        assert abs(t - (k * period + HOLD_S / 2)) < 0.1  # near the middle of it


def test_every_frame_matches_ground_truth(puppet, held_session):
    truth = load_truth(held_session / "truth.json")
    sk = Skeleton(puppet)
    errors = []

    def check(fit, images, cameras):
        true_pose = pose_from_angles(puppet, np.array(truth["angles_rad"][fit.index]))
        d = np.linalg.norm(sk.marker_positions(fit.result.pose.R_local) - sk.marker_positions(true_pose.R_local),
                           axis=1)
        errors.append(100 * d.mean() / puppet.height_m)

    report = replay([held_session], puppet, keys="every", on_frame=check)
    assert len(report.timeline) == report.frames == truth["frames"]
    assert np.median(errors) < 0.5 and max(errors) < 2.0
    nth = replay([held_session], puppet, keys="nth", nth=10)
    assert len(nth.timeline) == len(range(0, report.frames, 10))


def test_lost_frames_are_flagged_and_the_run_goes_on(puppet, held_session):
    multi, cams, _ = open_sources([held_session])
    tracker = Tracker(puppet, cams, MarkerDetector(default_profile(puppet), puppet.marker_names),
                      lock_rig_after=5)
    fits = []
    with multi:
        for fs in multi:
            images = [f.image for f in fs.frames]
            if fs.index == 20:
                images = [np.full_like(img, 90) for img in images]  # every marker gone: lens cap, lights out
            if 30 <= fs.index < 35:
                images[1] = None  # camera 1 dropped these frames
            fits.append(tracker.step(images, index=fs.index))
    assert fits[20].failed and "no marker" in fits[20].reason
    assert not fits[21].failed  # solved cold again on the next frame
    assert tracker.rig_locked
    for f in fits[30:35]:
        assert not f.failed and "sat this frame out" in f.result.message
        assert f.result.views[1] is not None  # the locked rig still places camera 1
    assert sum(f.failed for f in fits) == 1


def test_videos_of_different_lengths(puppet, held_session, tmp_path):
    session = load_session(held_session)
    a, b = (cam.video for cam in session.cameras)
    short = tmp_path / "short.avi"
    cap = cv2.VideoCapture(str(b))
    w = cv2.VideoWriter(str(short), cv2.VideoWriter_fourcc(*"MJPG"), FPS, (640, 480))
    for _ in range(40):
        ok, img = cap.read()
        w.write(img)
    w.release()
    calib = [str(cam.calibration) for cam in session.cameras]
    report = replay([a, short], puppet, keys="every", calibrations=calib)
    assert report.frames == session.sets  # the run goes on after camera 1 ends
    after = [r for r in report.rows if r.index >= 40]
    # camera 0 alone carries most of them; a frame where the hand hides too much of it to determine the pose
    # says so instead of guessing
    assert sum(not r.failed for r in after) >= 0.8 * len(after)
    assert all("too few markers" in r.reason for r in after if r.failed)
    assert len(report.timeline) == report.frames - report.failed_frames


def test_a_video_that_does_not_open(puppet, tmp_path):
    bad = tmp_path / "broken.avi"
    bad.write_bytes(b"not a video")
    with pytest.raises(CaptureError, match="broken.avi"):
        replay([bad, bad.with_name("other.avi")], puppet)


def test_replay_command_writes_everything(held_session, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["replay", str(held_session), "--out", str(out), "--overlay", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "keys          3" in text and "failed frames 0" in text
    for name in ("animation.puppetcam", "animation.bvh", "animation.gltf", "animation.json", "frames.csv",
                 "fit_plot.png", "overlay_cam0.avi", "overlay_cam1.png"):
        assert (out / name).is_file(), name
    assert cv2.imread(str(out / "fit_plot.png")) is not None
    cap = cv2.VideoCapture(str(out / "overlay_cam0.avi"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == load_session(held_session).sets
    from puppetcam.project import load_project

    assert len(load_project(out / "animation.puppetcam").timeline) == 3


def test_bench_replay_reports_the_figures(held_session, tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "replay", "--sample", str(held_session), "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    for key in ("frame_sets_per_s", "peak_rss_mb", "median_error_pct_height", "p95_error_pct_height",
                "failed_frames"):
        assert key in report
    assert report["failed_frames"] == 0 and report["median_error_pct_height"] < 0.5


def test_demo_needs_its_samples(monkeypatch, tmp_path, capsys, held_session):
    from puppetcam import data

    monkeypatch.setattr(data, "SAMPLES_DIR", tmp_path)
    assert main(["demo", "--out", str(tmp_path / "o")]) == 2
    assert "bundled sample is not there" in capsys.readouterr().err
    shutil.copytree(held_session, tmp_path / "keyframes")
    assert main(["demo", "--out", str(tmp_path / "o"), "--quiet"]) == 0
    assert (tmp_path / "o" / "keyframes.bvh").is_file()


def test_holds_of_the_bundled_sample(puppet):
    """The demo's session: one key per pose the (synthetic) animator held, each inside its hold."""
    from puppetcam.data import sample_session

    session = sample_session("keyframes")
    truth = load_truth(session / "truth.json")
    angles = np.array(truth["angles_rad"])
    still = np.r_[False, np.all(np.abs(np.diff(angles, axis=0)) < 1e-9, axis=1)]
    holds, start = [], None
    for f, s in enumerate(np.r_[still, False]):  # runs of unchanged poses, from their first frame
        if s and start is None:
            start = f - 1
        elif not s and start is not None:
            holds.append((start / truth["fps"], (f - 1) / truth["fps"]))
            start = None
    report = replay([session], puppet, keys="holds")
    assert len(report.timeline) == len(holds) >= 3
    for t, (a, b) in zip(report.timeline.times, holds):
        assert a <= t <= b


@pytest.mark.parametrize("name", ["walk", "keyframes"])
def test_every_frame_of_the_bundled_samples_matches_its_truth(puppet, name):
    """Frame by frame, not only on average: a limb left on the wrong side for a few frames (a hand over a
    marker, the fit recovered cold and tracked on from the mirror twin) is a few percent of the height off."""
    from puppetcam.data import sample_session

    session = sample_session(name)
    truth = load_truth(session / "truth.json")
    skel = Skeleton(puppet)
    errors = {}

    def on_frame(fit, images, cameras):
        assert not fit.failed, f"frame {fit.index}: {fit.reason}"
        true = pose_from_angles(puppet, np.asarray(truth["angles_rad"][fit.index], dtype=float))
        d = skel.marker_positions(fit.result.pose.R_local) - skel.marker_positions(true.R_local)
        errors[fit.index] = 100.0 * float(np.linalg.norm(d, axis=1).mean()) / puppet.height_m

    report = replay([session], puppet, keys="every", on_frame=on_frame)
    assert len(errors) == report.frames == truth["frames"]
    worst = max(errors, key=errors.get)
    assert np.median(list(errors.values())) < 0.3
    assert errors[worst] < 1.0, f"frame {worst} is {errors[worst]:.2f} % of the height off"
