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


def test_synth_shots_options_are_checked(tmp_path, capsys):
    assert main(["synth", "--shots", "17", "--out", str(tmp_path / "x")]) != 0
    assert "--shots must be from 1 to 16, got 17" in capsys.readouterr().err


def test_bench_shots_writes_the_report(tmp_path, capsys):
    path = tmp_path / "shots.json"
    assert main(["bench", "shots", "-n", "2", "--rendered", "1", "--quiet", "--json", str(path)]) == 0
    text = capsys.readouterr().out
    assert "right 1st" in text and "turntable" in text and "rendered" in text
    report = json.loads(path.read_text())
    assert {r["geometry"] for r in report["rows"]} == {"orbit", "turntable"}
    assert all(0.0 <= r["detected_10pct"] <= 1.0 and np.isfinite(r["median_solve_ms"]) for r in report["rows"])
