"""`puppetcam shots`: a shot folder keyed through the command line, against the bundled sample's ground truth."""

import json
import re
import shutil

import cv2
import numpy as np
import pytest

import puppetcam
from puppetcam import FileFormatError
from puppetcam.cli import main
from puppetcam.model.kinematics import joint_positions, pose_from_angles
from puppetcam.pipeline.reshoot import resolve_key
from puppetcam.pipeline.shot_keys import key_shots
from puppetcam.project import load_project
from puppetcam.shots.folder import load_shot_folder

PUPPET = puppetcam.default_puppet()
SAMPLE = puppetcam.data.sample_session("shots")


def _truth_pose(pose_name):
    truth = json.loads((SAMPLE / pose_name / "truth.json").read_text())
    return pose_from_angles(PUPPET, np.array(truth["shots"][0]["angles_rad"]))


def _joint_error_pct(pose, truth):
    err = np.linalg.norm(joint_positions(PUPPET, pose) - joint_positions(PUPPET, truth), axis=1)
    return 100.0 * float(np.median(err)) / PUPPET.height_m


@pytest.fixture(scope="module")
def keyed(tmp_path_factory):
    out = tmp_path_factory.mktemp("keyed")
    assert main(["shots", "shots", "--out", str(out), "--quiet", "--bvh-names", "mixamo"]) == 0
    return out


def test_the_sample_keyed_through_the_cli_is_within_half_a_percent_of_the_height(keyed):
    project = load_project(keyed / "shots.puppetcam")
    assert len(project.timeline) == 3 and [len(k.shots) for k in project.timeline.keys] == [3, 2, 3]
    for key, name in zip(project.timeline.keys, ("pose1", "pose2", "pose3")):
        # measured: 0.22 %, 0.04 % and 0.17 % of the height (pose1 orbit of 3, pose2 of 2, pose3 turntable of 3)
        assert _joint_error_pct(key.pose, _truth_pose(name)) < 0.5, name
        assert key.review == ""  # held, and more than one shot: nothing to look at
    assert (keyed / "shots.bvh").is_file() and (keyed / "shots.gltf").is_file() and (keyed / "shots.json").is_file()
    assert (keyed / "shots.bvh").read_text().splitlines()[1] == "ROOT Hips"  # --bvh-names mixamo
    rows = (keyed / "shots.csv").read_text().splitlines()
    assert rows[0].startswith("pose,file,markers") and len(rows) == 9 and all(r.endswith(",held") for r in rows[1:])


def test_the_project_reopens_and_a_key_is_solved_again_from_its_shots(keyed):
    project = load_project(keyed / "shots.puppetcam")
    key = project.timeline.keys[2]
    assert not key.shots[0].source.path.startswith("/")  # relative to the project: it moves with its shots
    new, out = resolve_key(PUPPET, key, base=keyed)
    assert out and len(new.shots) == 3 and new.time_s == key.time_s
    assert _joint_error_pct(new.pose, _truth_pose("pose3")) < 0.5


def _copy_sample(tmp_path):
    folder = tmp_path / "shots"
    shutil.copytree(SAMPLE, folder)
    return folder


def test_a_shot_with_no_marker_is_skipped_with_a_note_naming_it(tmp_path, capsys):
    folder = _copy_sample(tmp_path)
    cv2.imwrite(str(folder / "pose1" / "shot04.jpg"), np.full((480, 640, 3), 128, np.uint8))  # a blank wall
    doc = json.loads((folder / "shots.json").read_text())
    doc["poses"][0]["shots"].append({"file": "pose1/shot04.jpg"})
    (folder / "shots.json").write_text(json.dumps(doc))
    assert main(["shots", str(folder), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "shot04.jpg: no marker found: skipped" in text
    assert "pose1            4     3" in text  # four shots, three solved
    key = load_project(tmp_path / "out" / "shots.puppetcam").timeline.keys[0]
    assert len(key.shots) == 3 and _joint_error_pct(key.pose, _truth_pose("pose1")) < 0.5


def test_a_pose_of_one_shot_is_solved_as_one_view_and_said_so(tmp_path, capsys):
    # the subfolder layout (no manifest): one pose per folder of images
    folder = tmp_path / "poses"
    for name, shots in (("a", ["shot01.jpg", "shot02.jpg", "shot03.jpg"]), ("b", ["shot01.jpg"])):
        (folder / name).mkdir(parents=True)
        for s in shots:
            shutil.copy(SAMPLE / ("pose1" if name == "a" else "pose2") / s, folder / name / s)
    calib = SAMPLE / "cam0.calib.yaml"
    assert main(["shots", str(folder), "--out", str(tmp_path / "out"), "--calibration", str(calib), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "one shot: solved as one view" in text
    keys = load_project(tmp_path / "out" / "shots.puppetcam").timeline.keys
    assert len(keys) == 2 and keys[0].review == "" and "solved as one view" in keys[1].review


def test_a_folder_of_images_is_one_pose(tmp_path):
    for s in ("shot01.jpg", "shot02.jpg"):
        shutil.copy(SAMPLE / "pose2" / s, tmp_path / s)
    report = key_shots(tmp_path, PUPPET, calibrations=SAMPLE / "cam0.calib.yaml")
    assert report.folder.layout == "images" and report.keyed == 1
    assert _joint_error_pct(report.timeline.keys[0].pose, _truth_pose("pose2")) < 0.5


def test_a_folder_that_is_not_a_shot_set_is_named(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("hello")
    assert main(["shots", str(tmp_path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"{tmp_path}: not a shot set: no shots.json, and no images" in err
    assert main(["shots", str(tmp_path / "gone"), "--out", str(tmp_path / "out")]) == 2
    assert "gone: no such shot folder" in capsys.readouterr().err


@pytest.mark.parametrize("change, message", [
    (lambda d: d["poses"][1]["shots"].append({"file": "pose2/missing.jpg"}), r"pose2/missing\.jpg: cannot read shot 3 "
                                                                              r"of pose 'pose2': no such file"),
    (lambda d: d["poses"][0].update(shots=[]), r"shots\.json.*poses\[0\]\.shots.*must hold 1 to 16 items"),
    (lambda d: d["poses"][2]["shots"][0].update(camera="cam9"), r"poses\[2\]\.shots\[0\]\.camera.*'cam9' is not one "
                                                                 r"of the cameras listed \(cam0\)"),
    (lambda d: d["poses"][0]["shots"][0].update(fram=2), r"poses\[0\]\.shots\[0\]\.fram.*unknown field"),
    (lambda d: d.update(version=7), r"shots\.json.*unsupported version 7"),
])
def test_a_bad_manifest_or_shot_file_is_named(tmp_path, capsys, change, message):
    folder = _copy_sample(tmp_path)
    doc = json.loads((folder / "shots.json").read_text())
    change(doc)
    (folder / "shots.json").write_text(json.dumps(doc))
    assert main(["shots", str(folder), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert re.search(message, capsys.readouterr().err)


def test_a_shot_of_another_size_than_its_calibration_is_named(tmp_path):
    folder = _copy_sample(tmp_path)
    image = cv2.imread(str(folder / "pose2" / "shot02.jpg"))
    cv2.imwrite(str(folder / "pose2" / "shot02.jpg"), cv2.resize(image, (320, 240)))
    with pytest.raises(ValueError, match=r"pose2/shot02\.jpg: the image is 320x240 but camera 'cam0' \(.*cam0\.calib"
                                         r"\.yaml\) is 640x480"):
        key_shots(folder, PUPPET)


def test_no_pose_keyed_is_a_failure_with_the_reason(tmp_path, capsys):
    (tmp_path / "p").mkdir()
    cv2.imwrite(str(tmp_path / "p" / "blank.png"), np.full((480, 640, 3), 90, np.uint8))
    assert main(["shots", str(tmp_path / "p"), "--out", str(tmp_path / "out"), "--quiet"]) == 1
    text = capsys.readouterr().out
    assert "no shot with markers: not keyed" in text and "keys        0 of 1 poses" in text


def test_a_malformed_manifest_is_a_file_format_error(tmp_path):
    (tmp_path / "shots.json").write_text('{"format": "puppetcam.shots", "version": 1, "poses": [3]}')
    with pytest.raises(FileFormatError, match=r"poses\[0\].*must be an object"):
        load_shot_folder(tmp_path)


def test_a_pose_that_moved_between_shots_is_keyed_with_the_check_s_verdict(tmp_path, capsys):
    shots = tmp_path / "moved"
    assert main(["synth", "--shots", "3", "--spacing", "45", "--move", "0.12", "--seed", "2", "--out", str(shots)]) == 0
    assert "r_elbow moved before shot 3" in capsys.readouterr().out
    assert main(["shots", str(shots), "--out", str(tmp_path / "out"), "--quiet",
                 "--calibration", str(SAMPLE / "cam0.calib.yaml")]) == 0
    text = capsys.readouterr().out
    # the elbow joint turned: the wrist marker is the one that moved (truth.json's moved_markers), named first
    assert "the puppet moved between shot02.png and shot03.png (r_wrist" in text
    key = load_project(tmp_path / "out" / "shots.puppetcam").timeline.keys[0]
    assert "the puppet moved between shots 2 and 3" in key.review  # the app shows the key as wanting a look
