"""Intrinsics in OpenCV FileStorage YAML."""

import cv2
import numpy as np
import pytest

from calib_scene import CHARUCO
from puppetcam import FileFormatError
from puppetcam.calibration.yaml_io import load_calibration, load_intrinsics, save_intrinsics
from puppetcam.model.camera import Intrinsics, default_intrinsics

K = np.array([[612.25, 0.0, 327.5], [0.0, 608.125, 236.5], [0.0, 0.0, 1.0]])
DIST = np.array([-0.28, 0.11, 0.0012, -0.0008, -0.02])


def test_round_trip(tmp_path):
    intr = Intrinsics(K, DIST, 640, 480)
    path = tmp_path / "calib" / "cam0.yaml"
    save_intrinsics(path, intr, rms_px=0.137, board=CHARUCO, camera_name="cam0", views=25)
    back = load_calibration(path)
    np.testing.assert_array_equal(back.intrinsics.K, K)
    np.testing.assert_array_equal(back.intrinsics.dist, DIST)
    assert (back.intrinsics.width, back.intrinsics.height, back.intrinsics.calibrated) == (640, 480, True)
    assert back.rms_px == pytest.approx(0.137) and back.board == CHARUCO
    assert back.camera_name == "cam0" and back.views == 25 and back.calibration_time.endswith("Z")
    assert not list(path.parent.glob(".*tmp"))  # the atomic save left no temporary file


def test_opencv_filestorage_reads_our_file(tmp_path):
    path = tmp_path / "cam0.yaml"
    save_intrinsics(path, Intrinsics(K, DIST, 640, 480), rms_px=0.2, board=CHARUCO)
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    np.testing.assert_array_equal(fs.getNode("camera_matrix").mat(), K)
    np.testing.assert_array_equal(fs.getNode("distortion_coefficients").mat().ravel(), DIST)
    assert fs.getNode("image_width").real() == 640 and fs.getNode("image_height").real() == 480
    assert fs.getNode("rms").real() == pytest.approx(0.2)
    assert fs.getNode("board").getNode("dictionary").string() == "DICT_5X5_100"
    assert fs.getNode("format").string() == "puppetcam.intrinsics"
    fs.release()


def test_reads_a_plain_opencv_calibration_file(tmp_path):
    path = tmp_path / "out_camera_data.yml"
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 1280)
    fs.write("image_height", 720)
    fs.write("camera_matrix", K * [[2, 1, 2], [1, 1.5, 1.5], [1, 1, 1]])
    fs.write("distortion_coefficients", DIST.reshape(5, 1))
    fs.write("avg_reprojection_error", 0.31)
    fs.release()
    calib = load_calibration(path)
    assert calib.intrinsics.width == 1280 and calib.rms_px == pytest.approx(0.31) and calib.board is None


def test_the_uncalibrated_default_round_trips(tmp_path):
    guess = default_intrinsics(640, 480, hfov_deg=70)
    save_intrinsics(tmp_path / "guess.yaml", guess)
    back = load_intrinsics(tmp_path / "guess.yaml")
    assert not back.calibrated and np.allclose(back.K, guess.K)
    assert np.isnan(load_calibration(tmp_path / "guess.yaml").rms_px)


def _write(path, text):
    path.write_text(text)
    return path


@pytest.mark.parametrize("text,field", [
    ("%YAML:1.0\nimage_width: 640\nimage_height: 480\n", "camera_matrix: missing"),
    ('%YAML:1.0\nformat: "puppetcam.intrinsics"\nversion: 7\n', "version: unsupported version 7"),
    ('%YAML:1.0\nformat: "puppetcam.rig"\nversion: 1\n', "format"),
    ("%YAML:1.0\ncamera_matrix: 3\n", "camera_matrix: expected an !!opencv-matrix"),
])
def test_bad_files_name_the_file_and_field(tmp_path, text, field):
    path = _write(tmp_path / "bad.yaml", text)
    with pytest.raises(FileFormatError, match=field) as err:
        load_calibration(path)
    assert str(path) in str(err.value)


def test_not_yaml_and_missing_files(tmp_path):
    with pytest.raises(FileFormatError, match="no such calibration file"):
        load_calibration(tmp_path / "nope.yaml")
    path = _write(tmp_path / "junk.yaml", "{{{{ this is : not : yaml ]]]")
    with pytest.raises(FileFormatError, match="junk.yaml"):
        load_calibration(path)
    good = tmp_path / "w.yaml"
    save_intrinsics(good, Intrinsics(K, DIST, 640, 480))
    text = good.read_text().replace("image_width: 640", "image_width: 64.5")
    with pytest.raises(FileFormatError, match="image_width: must be an integer"):
        load_calibration(_write(good, text))
    with pytest.raises(ValueError, match=r"\.yaml or \.yml"):
        save_intrinsics(tmp_path / "cam0.txt", Intrinsics(K, DIST, 640, 480))
