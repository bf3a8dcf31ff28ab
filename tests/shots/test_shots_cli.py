"""The shots commands: `puppetcam synth --shots` renders a shot set, `puppetcam bench shots` measures them."""

import json

import cv2
import numpy as np

import puppetcam
from puppetcam.cli import main
from puppetcam.markers.detector import MarkerDetector
from puppetcam.markers.profile import default_profile
from puppetcam.model import default_intrinsics
from puppetcam.shots import FrameSource, Shot, ShotSet, solve_shots

PUPPET = puppetcam.default_puppet()


def test_synth_renders_a_shot_set_that_solves(tmp_path, capsys):
    out = tmp_path / "shots"
    assert main(["synth", "--shots", "2", "--spacing", "60", "--seed", "3", "--out", str(out)]) == 0
    assert "2 shots 60 degrees apart" in capsys.readouterr().out
    truth = json.loads((out / "truth.json").read_text())
    assert truth["format"] == "puppetcam.shots-truth" and len(truth["shots"]) == 2
    detector = MarkerDetector(default_profile(PUPPET), PUPPET.marker_names)
    shots = []
    for entry in truth["shots"]:
        image = cv2.imread(str(out / entry["image"]))
        shots.append(Shot(detector.detect(image).points_px, "cam0", default_intrinsics(640, 480),
                          FrameSource(str(out / entry["image"]))))
    # the uncalibrated guess for the intrinsics (60 degrees) is not the renderer's f = 600 px: still one pose
    result = solve_shots(PUPPET, ShotSet(tuple(shots)))
    assert result and result.moved == (), result.message


def test_synth_shots_write_the_true_calibration_that_shots_uses_when_asked(tmp_path, capsys):
    from puppetcam.calibration.yaml_io import load_intrinsics
    from puppetcam.project import load_project

    out, calib = tmp_path / "shots", tmp_path / "calib"
    assert main(["synth", "--shots", "3", "--width", "800", "--height", "600", "--seed", "5", "--out", str(out),
                 "--calib-dir", str(calib)]) == 0
    assert "--calibration" in capsys.readouterr().out
    truth = json.loads((out / "truth.json").read_text())
    assert truth["calibrations"] == {"cam0": "cam0.calib.yaml"}
    cam = load_intrinsics(out / "cam0.calib.yaml")
    np.testing.assert_allclose(cam.K, truth["shots"][0]["K"])
    assert (cam.width, cam.height) == (800, 600) and cam.focal_px == 750.0
    assert (calib / "shots_cam0.yaml").read_text() == (out / "cam0.calib.yaml").read_text()
    # the folder still reads as one held pose of three shots (the YAML is no shot)
    for args, focal in (([], None), (["--calibration", str(out / "cam0.calib.yaml")], 750.0)):
        keyed = tmp_path / f"keyed{len(args)}"
        assert main(["shots", str(out), "--out", str(keyed)] + args) == 0, capsys.readouterr().err
        assert "3     3" in capsys.readouterr().out
        used = load_project(keyed / "shots.puppetcam").cameras[0].intrinsics
        assert (used.focal_px == focal) if focal else (used.focal_px != 750.0)


def test_synth_shots_options_are_checked(tmp_path, capsys):
    assert main(["synth", "--shots", "17", "--out", str(tmp_path / "x")]) != 0
    assert "--shots must be from 1 to 16, got 17" in capsys.readouterr().err


def test_bench_shots_writes_the_report(tmp_path, capsys):
    path = tmp_path / "shots.json"
    assert main(["bench", "shots", "-n", "2", "--rendered", "1", "--quiet", "--json", str(path)]) == 0
    text = capsys.readouterr().out
    assert "right 1st" in text and "turntable" in text and "rendered" in text
    report = json.loads(path.read_text())
    assert {r["geometry"] for r in report["rows"]} == {"orbit", "turntable", "rig", "rig free"}
    assert all(0.0 <= r["detected_10pct"] <= 1.0 and np.isfinite(r["median_solve_ms"]) for r in report["rows"])
