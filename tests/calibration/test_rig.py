"""Relative camera poses from a board seen by several cameras at once."""

import json

import cv2
import numpy as np
import pytest

import rig_scene
from calib_scene import CHARUCO, CHESSBOARD
from puppetcam import FileFormatError
from puppetcam.calibration.rig import collect_rig_views, estimate_rig
from puppetcam.calibration.rig_file import load_rig, save_rig
from puppetcam.capture import Frame, FrameSet


def framesets(scene):
    ids = ("cam0", "cam1", "cam2")
    return [FrameSet(k, ids, tuple(Frame(images[c], k, k / 30.0, c) for c in ids), 0.0, ()) for k, images in
            enumerate(scene)]


def rotation_error_deg(R1, R2):
    return np.degrees(np.linalg.norm(cv2.Rodrigues(R1 @ R2.T)[0]))


def assert_matches_truth(rig):
    truth = rig_scene.truth()
    for cam in rig.cameras:
        R, t = truth[cam.camera_id]
        assert rotation_error_deg(cam.R_cam_from_rig, R) < 0.3, cam.camera_id
        assert np.linalg.norm(cam.centre_in_rig - (-R.T @ t)) < 0.004, cam.camera_id  # within 4 mm
    assert rig.rms_px < 0.5


def test_rig_poses_are_recovered():
    observations = collect_rig_views(framesets(rig_scene.scene()), CHARUCO)
    assert len(observations) >= 8 and all(len(o) >= 2 for o in observations)
    rig = estimate_rig(observations, rig_scene.intrinsics(), board=CHARUCO)
    assert rig.reference == "cam0" and rig.camera("cam0").t_cam_from_rig.tolist() == [0, 0, 0]
    assert_matches_truth(rig)
    # another reference: the poses are the same cameras expressed in cam1's frame
    other = estimate_rig(observations, rig_scene.intrinsics(), reference="cam1")
    R01 = other.camera("cam0").R_cam_from_rig
    assert rotation_error_deg(R01, rig.camera("cam1").R_cam_from_rig.T) < 0.3


def test_rig_file_round_trip(tmp_path):
    observations = collect_rig_views(framesets(rig_scene.scene()), CHARUCO)
    rig = estimate_rig(observations, rig_scene.intrinsics(), board=CHARUCO)
    save_rig(tmp_path / "calib" / "rig.json", rig)
    doc = json.loads((tmp_path / "calib" / "rig.json").read_text())
    assert doc["format"] == "puppetcam.rig" and doc["version"] == 1 and doc["units"] == "m"
    back = load_rig(tmp_path / "calib" / "rig.json")
    assert back.camera_ids == rig.camera_ids and back.board == CHARUCO and back.sets == rig.sets
    for a, b in zip(rig.cameras, back.cameras):
        np.testing.assert_allclose(a.R_cam_from_rig, b.R_cam_from_rig, atol=1e-12)
        np.testing.assert_allclose(a.t_cam_from_rig, b.t_cam_from_rig, atol=1e-12)
        np.testing.assert_array_equal(a.intrinsics.K, b.intrinsics.K)
        assert a.R_cam_from_rig.shape == (3, 3) and a.t_cam_from_rig.shape == (3,)


def test_rig_needs_shared_views_and_a_charuco_board():
    sets = framesets(rig_scene.scene())
    with pytest.raises(ValueError, match="ChArUco"):
        collect_rig_views(sets, CHESSBOARD)
    observations = collect_rig_views(sets, CHARUCO)
    only01 = [{c: v for c, v in o.items() if c != "cam2"} for o in observations]
    only01 = [o for o in only01 if len(o) >= 2]
    with pytest.raises(ValueError, match=r"\['cam2'\] never saw the board together"):
        estimate_rig(only01, rig_scene.intrinsics())
    with pytest.raises(ValueError, match="reference camera 'cam9'"):
        estimate_rig(observations, rig_scene.intrinsics(), reference="cam9")


@pytest.mark.parametrize("edit,field", [
    (lambda d: d.update(version=3), "version"),
    (lambda d: d["cameras"][1].update(R_cam_from_rig=[[1, 0, 0], [0, 1, 0], [0, 0, 2]]),
     r"rig\.json: cameras\[1\]\.R_cam_from_rig: is not a rotation matrix: orthonormality error"),
    (lambda d: d["cameras"][0].update(R_cam_from_rig=[[0, 1, 0], [1, 0, 0], [0, 0, 1]]),
     r"rig\.json: cameras\[0\]\.R_cam_from_rig: is not a rotation matrix: determinant -1, a reflection"),
    (lambda d: d["cameras"][0].pop("K"), r"cameras\[0\].K: missing"),
    (lambda d: d.update(reference="camX"), "reference"),
    (lambda d: d.update(units="mm"), "units"),
])
def test_bad_rig_files_name_the_field(tmp_path, edit, field):
    observations = collect_rig_views(framesets(rig_scene.scene()), CHARUCO)
    rig = estimate_rig(observations, rig_scene.intrinsics())
    path = tmp_path / "rig.json"
    save_rig(path, rig)
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc))
    with pytest.raises(FileFormatError, match=field) as err:
        load_rig(path)
    assert "rig.json" in str(err.value)
