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
    with pytest.raises(FileFormatError, match="no such file"):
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


# --- the pure-Python reader (issue 11: OpenCV's parser corrupted the heap on a matrix without cols) -------------

from puppetcam.calibration import cvyaml  # noqa: E402

OURS = """%YAML 1.2
---
format: "puppetcam.intrinsics"
version: 1
camera_name: "cam 0 # not a comment"
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 612.25, 0., 327.5, 0., 608.125, 236.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.28000000000000003, 0.11, 0.0011999999999999999,
       -0.00080000000000000004, -0.02 ]
rms: 0.137
calibrated: 1
views: 25
"""


def test_load_calibration_never_hands_the_file_to_opencv(tmp_path, monkeypatch):
    import puppetcam.calibration.yaml_io as yaml_io

    def refuse(*args, **kwargs):
        raise AssertionError("cv2.FileStorage must not parse a file from outside")
    path = _write(tmp_path / "cam0.yaml", OURS)
    monkeypatch.setattr(yaml_io.cv2, "FileStorage", refuse)
    calib = load_calibration(path)
    np.testing.assert_array_equal(calib.intrinsics.K, K)
    np.testing.assert_array_equal(calib.intrinsics.dist, DIST)
    assert calib.camera_name == "cam 0 # not a comment" and calib.views == 25 and calib.rms_px == 0.137


def test_reads_what_opencv_4_and_its_calibration_sample_write(tmp_path):
    text = """%YAML:1.0
---
calibration_time: "Mon Jan  1 10:00:00 2026"
nframes: 3
image_width: 1280
image_height: 720
board_width: 9
board_height: 6
square_size: 2.5000000000000000e+01
# flags: +fix_aspectRatio +zero_tangent_dist
flags: 14
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1.2245000000000000e+03, 0., 6.5500000000000000e+02, 0.,
       9.1218750000000000e+02, 3.5475000000000000e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -2.8e-01, 1.1e-01, 0., 0., -2.0e-02 ]
avg_reprojection_error: 3.1e-01
per_view_reprojection_errors: !!opencv-matrix
   rows: 3
   cols: 1
   dt: f
   data: [ 3.00000012e-01, 2.50000000e-01, 4.00000006e-01 ]
extrinsic_parameters: !!opencv-matrix
   rows: 1
   cols: 6
   dt: d
   data: [ 0.1, 0.2, 0.3, 1., 2., 3. ]
image_points: !!opencv-matrix
   rows: 1
   cols: 2
   dt: "2f"
   data: [ 1., 2., 3., 4. ]
"""
    calib = load_calibration(_write(tmp_path / "out_camera_data.yml", text))
    assert calib.intrinsics.K[0, 0] == 1224.5 and calib.intrinsics.width == 1280 and calib.rms_px == 0.31
    assert calib.intrinsics.dist.shape == (5,) and calib.board is None and calib.intrinsics.calibrated


def test_opencv_and_puppetcam_read_each_others_files(tmp_path):
    theirs = tmp_path / "theirs.yaml"
    fs = cv2.FileStorage(str(theirs), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 800)
    fs.write("image_height", 600)
    fs.write("camera_matrix", np.array([[700.0, 0.5, 400.0], [0.0, 710.0, 300.0], [0.0, 0.0, 1.0]]))
    fs.write("distortion_coefficients", np.arange(1.0, 9.0).reshape(1, 8) / 100)
    fs.write("image_points", np.ones((2, 3, 2), np.float32))
    fs.startWriteStruct("nested", cv2.FileNode_MAP)
    fs.write("names", "a b c")
    fs.startWriteStruct("list", cv2.FileNode_SEQ)
    for v in (1, 2.5, "x"):
        fs.write("", v)
    fs.endWriteStruct()
    fs.endWriteStruct()
    fs.release()
    calib = load_calibration(theirs)
    assert calib.intrinsics.K[0, 1] == 0.5 and calib.intrinsics.dist.size == 8 and np.isnan(calib.rms_px)
    ours = tmp_path / "ours.yaml"
    save_intrinsics(ours, calib.intrinsics, rms_px=0.2, board=CHARUCO, camera_name="x: y # z")
    fs = cv2.FileStorage(str(ours), cv2.FILE_STORAGE_READ)
    np.testing.assert_array_equal(fs.getNode("camera_matrix").mat(), calib.intrinsics.K)
    assert fs.getNode("camera_name").string() == "x: y # z" and fs.getNode("board").getNode("legacy").real() == 0
    fs.release()
    back = load_calibration(ours)
    assert back.camera_name == "x: y # z" and back.board == CHARUCO and back.rms_px == 0.2
    np.testing.assert_array_equal(back.intrinsics.K, calib.intrinsics.K)
    np.testing.assert_array_equal(back.intrinsics.dist, calib.intrinsics.dist)


def _matrix_edit(old, new):
    assert old in OURS
    return OURS.replace(old, new, 1)


@pytest.mark.parametrize("text,field,problem", [
    (_matrix_edit("   cols: 3\n", ""), "line 8", "!!opencv-matrix without 'cols'"),
    (_matrix_edit("   cols: 3\n", "   colz: 3\n"), "line 8", "!!opencv-matrix without 'cols'"),
    (_matrix_edit("   rows: 3\n", "   rows: 4\n"), "line 8", "data holds 9 numbers, its size 4x3 needs 12"),
    (_matrix_edit("   cols: 3\n", "   cols: -3\n"), "line 8", "cols must be a count >= 0"),
    (_matrix_edit("   dt: d\n", "   dt: x\n"), "line 8", "unknown element type dt 'x'"),
    (_matrix_edit("0., 0., 1. ]", "0., 0. ]"), "line 8", "data holds 8 numbers"),
    (_matrix_edit("0., 0., 1. ]", "0., 0., 1. "), "line 12", "'\\[' is never closed"),
    (_matrix_edit("612.25,", "1e12,"), "camera_matrix", r"focal lengths must be in \(0, 1e\+06\] px"),
    (_matrix_edit("612.25,", "-612.25,"), "camera_matrix", "focal lengths"),
    (_matrix_edit("612.25,", ".Inf,"), "camera_matrix", "must be a finite 3x3 camera matrix"),
    (_matrix_edit("612.25,", "1e400,"), "line 12", "'1e400' is too large for a float"),
    (_matrix_edit("327.5,", ".Nan,"), "camera_matrix", "must be a finite 3x3"),
    (_matrix_edit("0., 0., 1. ]", "0., 0., 2. ]"), "camera_matrix", "last row 0 0 1"),
    (_matrix_edit("-0.28000000000000003", "-2.8e5"), "distortion_coefficients", "within 1000"),
    (_matrix_edit("   cols: 5\n", "   cols: 4\n").replace(", -0.02 ]", " ]"), "", None),  # 4 coefficients: fine
    (_matrix_edit("image_width: 640", "image_width: 0"), "image_width", r"must be an integer in \[1, 100000\]"),
    (_matrix_edit("image_height: 480", "image_height: 99999999999999999999999"), "line 7", "too large"),
    (_matrix_edit("image_height: 480", "image_height: -480"), "image_height", "must be an integer"),
    (_matrix_edit("image_width: 640", "image_width: 640\nimage_width: 320"), "line 7", "'image_width' appears twice"),
    (_matrix_edit("calibrated: 1", "calibrated: 2"), "calibrated", r"must be an integer in \[0, 1\]"),
    (_matrix_edit("rms: 0.137", "rms: .Inf"), "rms", "must be a finite number"),
    (_matrix_edit("rms: 0.137", "rms: [ 1, 2 ]"), "rms", "must be a number, got a list"),
    (_matrix_edit("version: 1", "version: 1.0"), "version", "unsupported version 1.0"),
    (_matrix_edit("image_width: 640", "\timage_width: 640"), "line 6", "a tab in the indentation"),
    (_matrix_edit("image_width: 640", "image_width: &a 640"), "line 6", "anchors, aliases"),
    (_matrix_edit("image_width: 640", "image_width: !!binary 640"), "line 6", "unsupported tag '!!binary'"),
    (_matrix_edit("views: 25", "views: 25\n---\nviews: 3"), "line 22", "a second document"),
    (_matrix_edit("views: 25", "views: " + "[" * 40 + "]" * 40), "line 21", "nested more than 16 deep"),
    (_matrix_edit("views: 25", "  views: 25"), "line 21", "unexpected indentation"),
    (_matrix_edit('camera_name: "cam 0 # not a comment"', 'camera_name: "cam 0'), "line 5", "unterminated string"),
    ("<?xml version='1.0'?>\n<opencv_storage></opencv_storage>\n", "", "an XML file"),
    ("\n\n", "", "the file is empty"),
])
def test_bad_calibration_files_are_refused_by_name(tmp_path, text, field, problem):
    path = _write(tmp_path / "cam.yaml", text)
    if problem is None:
        assert load_calibration(path).intrinsics.dist.size == 4
        return
    with pytest.raises(FileFormatError, match=problem) as info:
        load_calibration(path)
    assert str(info.value).startswith(f"{path}: ") and info.value.field == field and "\n" not in str(info.value)


def test_the_yaml_subset():
    text = """%YAML:1.0
---
a: 1   # a comment
b: 'it''s'
c: "tab\\there \\"q\\" \\u00e9"
seq:
   - 1
   - -2.5e-3
   - .Nan
   - word with spaces
maps:
   -
      x: 1
   - y: 2
     z: [ 1,
        2, 3 ]
same_indent:
- 1
- 2
flow: { x:1, y: [ 2, 3 ] }
nested:
   inner:
      deep: -.Inf
nd: !!opencv-nd-matrix
   sizes: [ 2, 1, 2 ]
   dt: i
   data: [ 1, 2, 3, 4 ]
"""
    doc = cvyaml.parse(text, "t.yaml")
    assert doc["a"] == 1 and doc["b"] == "it's" and doc["c"] == 'tab\there "q" \u00e9'
    assert doc["seq"][:2] == [1, -2.5e-3] and np.isnan(doc["seq"][2]) and doc["seq"][3] == "word with spaces"
    assert doc["maps"] == [{"x": 1}, {"y": 2, "z": [1, 2, 3]}] and doc["same_indent"] == [1, 2]
    assert doc["flow"] == {"x": 1, "y": [2, 3]} and doc["nested"]["inner"]["deep"] == -np.inf
    assert doc["nd"].data.shape == (2, 1, 2) and doc["nd"].data.dtype == np.int64 and doc["nd"].dt == "i"
    with pytest.raises(FileFormatError, match="line 1: !!opencv-matrix: data must hold integers"):
        cvyaml.parse("m: !!opencv-matrix\n  rows: 1\n  cols: 1\n  dt: i\n  data: [ 1.5 ]\n", "t.yaml")
