"""`puppetcam calibrate board|intrinsics|rig` end to end, on rendered views written to files."""

import argparse

import cv2
import numpy as np
import pytest

import rig_scene
from calib_scene import CHARUCO, K_TRUE, SIZE, views
from puppetcam.calibration.board import load_board_json, save_board_json
from puppetcam.calibration.rig_file import load_rig
from puppetcam.calibration.yaml_io import load_calibration, save_intrinsics
from puppetcam.cli import calibrate as calibrate_cli
from puppetcam.cli import record as record_cli


def run_cli(*argv):
    parser = argparse.ArgumentParser(prog="puppetcam")
    sub = parser.add_subparsers(dest="command", required=True)
    calibrate_cli.register(sub)
    record_cli.register(sub)
    args = parser.parse_args([str(a) for a in argv])
    return args.func(args)


def write_video(path, images, fourcc="FFV1"):
    writer = cv2.VideoWriter(str(path), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*fourcc), 10.0, SIZE)
    for image in images:
        writer.write(image)
    writer.release()
    return path


def test_board_command_writes_png_and_description(tmp_path, capsys):
    out = tmp_path / "prints" / "board.png"
    out.parent.mkdir()
    assert run_cli("calibrate", "board", "--out", out, "--squares", "8x6", "--square-mm", "30", "--marker-mm", "22",
                   "--dpi", "150") == 0
    assert load_board_json(out.with_suffix(".json")) == CHARUCO
    image = cv2.imread(str(out))
    assert image.shape[1] == 8 * round(30 / 25.4 * 150) + 2 * round(10 / 25.4 * 150)
    assert "ChArUco 8x6 squares of 30 mm" in capsys.readouterr().out
    with pytest.raises(ValueError, match="COLUMNSxROWS"):
        run_cli("calibrate", "board", "--out", out, "--squares", "8by6")


@pytest.mark.parametrize("container", ["video", "images"])
def test_intrinsics_command_from_a_video_or_image_folder(tmp_path, capsys, container):
    images = [image for image, _, _ in views(CHARUCO, 25, 1)]
    if container == "video":
        source = write_video(tmp_path / "calib.avi", images, fourcc="MJPG")
    else:
        source = tmp_path / "shots"
        source.mkdir()
        for k, image in enumerate(images):
            cv2.imwrite(str(source / f"shot{k}.png"), image)
    save_board_json(CHARUCO, tmp_path / "board.json")
    out = tmp_path / "calib" / "cam0.yaml"
    assert run_cli("calibrate", "intrinsics", "--source", source, "--out", out, "--board", tmp_path / "board.json",
                   "--step", "1", "--camera-name", "cam0", "--quiet") == 0
    text = capsys.readouterr().out
    assert "RMS reprojection error" in text and f"wrote {out}" in text and "warning" not in text
    calib = load_calibration(out)
    assert calib.intrinsics.K[0, 0] == pytest.approx(K_TRUE[0, 0], rel=0.01)
    assert abs(calib.intrinsics.K[0, 2] - K_TRUE[0, 2]) < 0.01 * SIZE[0]
    assert calib.board == CHARUCO and calib.camera_name == "cam0" and calib.rms_px < 0.6


def test_intrinsics_command_reports_bad_input(tmp_path):
    with pytest.raises(OSError, match="nothing.avi: no such file"):
        run_cli("calibrate", "intrinsics", "--source", tmp_path / "nothing.avi", "--out", tmp_path / "c.yaml")
    with pytest.raises(ValueError, match=r"\.yaml or \.yml"):
        run_cli("calibrate", "intrinsics", "--source", tmp_path / "x.avi", "--out", tmp_path / "c.txt")
    blank = write_video(tmp_path / "blank.avi", [np.full((480, 640, 3), 90, np.uint8)] * 5)
    with pytest.raises(ValueError, match="found in only 0 frames"):
        run_cli("calibrate", "intrinsics", "--source", blank, "--out", tmp_path / "c.yaml", "--quiet")


def test_rig_command_from_a_recorded_session(tmp_path, capsys):
    scene = rig_scene.scene()
    videos, calib_args = [], []
    for cid, intr in rig_scene.intrinsics().items():
        videos += ["--camera", write_video(tmp_path / f"{cid}.avi", [s[cid] for s in scene])]
        save_intrinsics(tmp_path / f"{cid}.yaml", intr)
        calib_args += ["--calibration", f"{cid}={tmp_path / f'{cid}.yaml'}"]
    session = tmp_path / "session"
    assert run_cli("record", *videos, *calib_args, "--codec", "ffv1", "--out", session, "--quiet") == 0
    out = tmp_path / "rig.json"
    assert run_cli("calibrate", "rig", "--session", session, "--out", out, "--step", "1", "--squares", "8x6",
                   "--square-mm", "30", "--marker-mm", "22", "--quiet") == 0
    assert "rig of 3 cameras from 10 sets" in capsys.readouterr().out
    rig = load_rig(out)
    truth = rig_scene.truth()
    for cam in rig.cameras:
        R, t = truth[cam.camera_id]
        assert np.linalg.norm(cam.centre_in_rig + R.T @ t) < 0.004
    # without calibrations the command says which camera needs one
    with pytest.raises(ValueError, match="no intrinsics for cam0, cam1, cam2"):
        run_cli("calibrate", "rig", "--video", f"cam0={tmp_path / 'cam0.avi'}", "--video",
                f"cam1={tmp_path / 'cam1.avi'}", "--video", f"cam2={tmp_path / 'cam2.avi'}", "--out", out)
