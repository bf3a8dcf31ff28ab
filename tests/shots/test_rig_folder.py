"""A shot folder taken by a locked rig plus a hand-held camera: manifest version 2 (rig poses, moments)."""

import json

import cv2
import numpy as np
import pytest

import puppetcam
from puppetcam import FileFormatError
from puppetcam.cli import main
from puppetcam.model.kinematics import Skeleton, pose_from_angles
from puppetcam.pipeline.shot_keys import key_shots
from puppetcam.project import load_project
from puppetcam.shots.folder import MANIFEST_NAME, HeldPose, ShotFile, load_shot_folder, manifest_document
from puppetcam.synth.motion import key_poses
from puppetcam.synth.shots import render_shots, rig_shots

PUPPET = puppetcam.default_puppet()


@pytest.fixture(scope="module")
def rig_folder(tmp_path_factory):
    """One held pose: rig0 and rig1 fired together (moment "1"), then a hand-held shot; the true rig in the
    manifest, the true intrinsics as a calibration beside it."""
    from puppetcam.calibration.yaml_io import intrinsics_yaml

    folder = tmp_path_factory.mktemp("rig")
    rng = np.random.default_rng(21)
    s = rig_shots(PUPPET, rng, rig_deg=40.0, hand_shots=1, pose=pose_from_angles(PUPPET, key_poses(PUPPET, rng, 1)[0]))
    images, _ = render_shots(PUPPET, s, rng)
    files = []
    for n, (shot, image) in enumerate(zip(s.shot_set, images)):
        name = f"shot{n + 1}.png"
        cv2.imwrite(str(folder / name), image)
        files.append(ShotFile(name, 0, shot.camera_id, shot.moment))
    (folder / "cam.calib.yaml").write_text(intrinsics_yaml(s.cameras[0], camera_name="synthetic"))
    rig = {cid: (R, t) for cid, R, t in zip(s.rig.camera_ids, s.rig.rig.R_cam_from_rig, s.rig.rig.t_cam_from_rig)}
    doc = manifest_document([HeldPose("pose1", tuple(files))], {c: "cam.calib.yaml" for c in ("rig0", "rig1", "hand")},
                            rig_poses=rig)
    (folder / MANIFEST_NAME).write_text(json.dumps(doc))
    return folder, s


def test_a_rig_folder_keys_with_its_moment_locked(rig_folder, tmp_path):
    folder, truth = rig_folder
    loaded = load_shot_folder(folder)
    assert loaded.rig.camera_ids == ("rig0", "rig1") and [s.moment for s in loaded.poses[0].shots] == ["1", "1", None]
    report = key_shots(loaded, PUPPET, project_dir=tmp_path)
    out = report.poses[0].result
    assert out and out.blocks.units == ((0, 1), (2,)) and out.blocks.locked == (True, False), out.message
    skel = Skeleton(PUPPET)
    err = np.linalg.norm(skel.marker_positions(out.result.pose.R_local) - skel.marker_positions(truth.pose.R_local),
                         axis=1)
    assert np.median(err) / PUPPET.height_m < 0.005
    project = report.to_project()
    placed = {c.camera_id: c.R_cam_from_rig is not None for c in project.cameras}
    assert placed == {"rig0": True, "rig1": True, "hand": False}
    assert report.timeline.keys[0].shots.moments == ("1", "1", None)


def test_the_command_keys_a_rig_folder(rig_folder, tmp_path, capsys):
    folder, _ = rig_folder
    assert main(["shots", str(folder), "--out", str(tmp_path), "--quiet"]) == 0
    assert "pose1" in capsys.readouterr().out
    project = load_project(tmp_path / "shots.puppetcam")
    assert [c.camera_id for c in project.cameras if c.R_cam_from_rig is not None] == ["rig0", "rig1"]


def test_a_version_1_manifest_is_still_written_without_a_rig():
    doc = manifest_document([HeldPose("p", (ShotFile("a.png"),))], {"cam0": None})
    assert doc["version"] == 1 and "moment" not in doc["poses"][0]["shots"][0]


@pytest.mark.parametrize("change, message", [
    (lambda d: d.update(version=1), r"poses\[0\]\.shots\[0\]\.moment.*unknown field|cameras\[0\].*unknown field"),
    (lambda d: [c.pop("R_cam_from_rig") for c in d["cameras"][1:2]] and
     [c.pop("t_cam_from_rig") for c in d["cameras"][1:2]], r"cameras\[0\]\.R_cam_from_rig.*only camera"),
    (lambda d: d["poses"][0]["shots"][1].update(camera="rig0"), r"shots\[1\]\.moment.*already took shot 1"),
    (lambda d: d["cameras"][0].update(R_cam_from_rig=[[2, 0, 0], [0, 1, 0], [0, 0, 1]]), r"cameras\[0\]\.R_cam_from_rig"),
    (lambda d: d["cameras"][0].pop("t_cam_from_rig"), r"cameras\[0\]\.t_cam_from_rig"),
])
def test_bad_rig_manifests_are_named(rig_folder, tmp_path, change, message):
    folder, _ = rig_folder
    doc = json.loads((folder / MANIFEST_NAME).read_text())
    change(doc)
    (tmp_path / MANIFEST_NAME).write_text(json.dumps(doc))
    with pytest.raises(FileFormatError, match=message):
        load_shot_folder(tmp_path)
