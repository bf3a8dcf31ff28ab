"""`puppetcam synth` writes a session that replay reads, with ground truth the detector and solver agree with."""

import json

import numpy as np
import pytest

from puppetcam.calibration.yaml_io import load_intrinsics
from puppetcam.capture.session import load_session, open_session
from puppetcam.cli import main
from puppetcam.markers import MarkerDetector, default_profile
from puppetcam.model.kinematics import Skeleton, pose_from_angles
from puppetcam.solve import solve
from puppetcam.synth.session import load_truth


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    out = tmp_path_factory.mktemp("synth") / "sess"
    calib = out.parent / "calib"
    assert main(["synth", "--motion", "keyframes", "--keys", "2", "--cameras", "2", "--out", str(out),
                 "--calib-dir", str(calib), "--fps", "10", "--seed", "3"]) == 0
    return out, calib


def test_session_opens_like_a_recording(session):
    out, calib = session
    s = load_session(out)
    assert s.complete and s.camera_ids == ("cam0", "cam1") and s.sets == 2 * 5 + 4
    truth = load_truth(out / "truth.json")
    assert truth["frames"] == s.sets
    assert sorted(p.name for p in calib.iterdir()) == ["sess_cam0.yaml", "sess_cam1.yaml"]
    K = load_intrinsics(out / "cam0.calib.yaml").K
    assert K[0, 0] == pytest.approx(600.0)
    multi = open_session(out)
    multi.open()
    try:
        n = 0
        while (fs := multi.read()) is not None:
            assert [f.image.shape for f in fs.frames] == [(480, 640, 3)] * 2
            n += 1
    finally:
        multi.close()
    assert n == s.sets


def test_detect_and_solve_on_the_session_recovers_the_pose(session, puppet):
    out, _ = session
    truth = load_truth(out / "truth.json")
    s = load_session(out)
    cams = [load_intrinsics(c.calibration) for c in s.cameras]
    det = MarkerDetector(default_profile(puppet), puppet.marker_names)
    multi = open_session(out)
    multi.open()
    try:
        fs = multi.read()
    finally:
        multi.close()
    pts = np.stack([det.detect(f.image).points_px for f in fs.frames])
    gt = np.stack([c["projections_px"][0] for c in truth["cameras"]])
    vis = np.stack([c["visible_fraction"][0] for c in truth["cameras"]]) >= 0.9
    err = np.linalg.norm(pts - gt, axis=2)[vis]
    assert np.nanmedian(err) < 0.6 and np.mean(np.isfinite(err)) > 0.95
    result = solve(puppet, pts, cams)
    assert result, result.message
    skel = Skeleton(puppet)
    P_true = skel.forward(pose_from_angles(puppet, np.array(truth["angles_rad"][0])).R_local)[1]
    P_fit = skel.forward(result.pose.R_local)[1]
    assert np.linalg.norm(P_fit - P_true, axis=1).mean() < 0.02 * puppet.height_m


def test_truth_file_is_versioned_and_credits_nothing_for_keyframes(session):
    doc = json.loads((session[0] / "truth.json").read_text())
    assert doc["format"] == "puppetcam.synth_truth" and doc["version"] == 1 and "credit" not in doc


@pytest.mark.parametrize("args, problem", [
    (["--motion", "walk.txt"], "keyframes' or a .bvh"),
    (["--cameras", "0"], "--cameras"),
    ([], "--out is required"),
])
def test_bad_synth_arguments(tmp_path, capsys, args, problem):
    extra = [] if "--out is required" in problem else ["--out", str(tmp_path / "x")]
    assert main(["synth", *args, *extra]) == 2
    assert problem in capsys.readouterr().err
