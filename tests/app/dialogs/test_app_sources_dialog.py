"""File > Open sources...: the probed cameras are listed; cameras with a mode, video files with a calibration
and sessions become the SourceSpec the window captures from; mistakes are reported naming the file while the
current capture goes on; a camera that does not open is reported by name. The command line's --size."""

import dataclasses
from pathlib import Path

import cv2
import numpy as np
import pytest

from puppetcam.pipeline.sources import SourceSpec
from app.dialogs.sources_dialog import SourcesDialog, open_sources_dialog
from puppetcam.calibration.yaml_io import load_intrinsics, save_intrinsics
from puppetcam.capture import CameraInfo, DeviceMode
from puppetcam.data import sample_session
from app_helpers import make_window, wait_for_fit

ROOT = Path(__file__).resolve().parents[3]
VIDEOS = [sample_session("keyframes") / f"cam{c}.avi" for c in range(2)]
CALIBS = [ROOT / "calib" / "samples" / f"keyframes_cam{c}.yaml" for c in range(2)]
CAMERAS = (CameraInfo(0, "/dev/video0", "Left cam", 0), CameraInfo(1, "/dev/video1", "Left cam", 1),
           CameraInfo(2, "/dev/video2", "Right cam", 0))


def _dialog(window, cameras=CAMERAS):
    return open_sources_dialog(window, probe=lambda: cameras)


def test_the_menu_opens_the_dialog_listing_the_probed_cameras(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, start=False)
    window.camera_probe = lambda: CAMERAS
    action = window.actions["open_sources"]
    assert action.text() == "Open &sources..."
    action.trigger()
    dialog = window.findChild(SourcesDialog)
    assert dialog is not None and dialog.isVisible()
    assert dialog.camera_labels() == ["/dev/video0 (Left cam)", "/dev/video1 (Left cam) - metadata node?",
                                      "/dev/video2 (Right cam)"]
    assert dialog.samples() == ["keyframes", "walk"]
    dialog.check_camera(2)
    window.camera_probe = lambda: CAMERAS[2:] + (CameraInfo(4, "/dev/video4", "New cam", 0),)
    dialog.probe = window.camera_probe
    dialog.refresh()  # the Refresh button: the tick on video2 survives, video4 appears
    assert dialog.camera_labels() == ["/dev/video2 (Right cam)", "/dev/video4 (New cam)"]
    assert dialog.is_checked(0) and not dialog.is_checked(1)
    dialog.reject()


def test_two_cameras_at_1280x720_15fps_reach_the_drivers(qtbot, tmp_path, fake_cameras):
    window = make_window(qtbot, tmp_path, start=False)
    dialog = _dialog(window)
    dialog.check_camera(0)
    dialog.check_camera(2)
    dialog.set_mode("1280x720", 15, mjpg=True)
    dialog.set_calibration("cameras", 1, CALIBS[1])  # video1 is not ticked: its calibration is not used
    dialog.accept()
    mode = DeviceMode(1280, 720, 15.0, "MJPG")
    assert window.spec == SourceSpec(devices=(0, 2), modes=(mode,))
    sources = [ch.source for ch in window.spec.open()[0]._channels]
    assert [(s.device, s.width, s.height, s.fps, s.fourcc) for s in sources] == [(0, 1280, 720, 15.0, "MJPG"),
                                                                                 (2, 1280, 720, 15.0, "MJPG")]
    qtbot.waitUntil(lambda: window.packet is not None, timeout=10000)
    opened = {c.device: c.props for c in fake_cameras.instances}
    for device in (0, 2):
        props = opened[device]
        assert (props[cv2.CAP_PROP_FRAME_WIDTH], props[cv2.CAP_PROP_FRAME_HEIGHT], props[cv2.CAP_PROP_FPS]) == \
            (1280, 720, 15.0)
        assert props[cv2.CAP_PROP_FOURCC] == cv2.VideoWriter_fourcc(*"MJPG")
    assert window.packet.images[0].shape == (720, 1280, 3) and not window.answers.warnings
    again = _dialog(window)  # opening the dialog again starts from what is playing
    assert [again.is_checked(r) for r in range(3)] == [True, False, True]
    assert (again.size_box.currentText(), again.fps_box.value(), again.mjpg_box.isChecked()) == ("1280x720", 15, True)
    again.reject()


def test_a_camera_that_does_not_open_is_reported_by_name_and_the_other_goes_on(qtbot, tmp_path, fake_cameras):
    fake_cameras.broken = {2}
    window = make_window(qtbot, tmp_path, start=False)
    dialog = _dialog(window)
    dialog.check_camera(0)
    dialog.check_camera(2)
    dialog.set_mode("640x480", 30, mjpg=False)
    dialog.set_calibration("cameras", 2, CALIBS[1])
    dialog.accept()
    assert window.spec.modes == (DeviceMode(640, 480, 30.0, None),)
    assert window.spec.calibrations == (None, str(CALIBS[1]))
    qtbot.waitUntil(lambda: bool(window.answers.warnings), timeout=10000)
    title, text = window.answers.warnings[0]
    assert title == "Camera not opened" and "/dev/video2 (cam1)" in text and "cannot be opened" in text
    assert "/dev/video0" not in text
    qtbot.waitUntil(lambda: window.packet is not None, timeout=10000)  # cam0 goes on alone
    assert window.packet.images[0].shape == (480, 640, 3) and window.packet.images[1] is None
    assert [s.state for s in window.packet.status] == ["ok", "disconnected"] and window.worker.isRunning()


def test_two_videos_with_a_calibration_play_in_the_window(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, start=False)
    cam1 = load_intrinsics(CALIBS[1])
    K = cam1.K.copy()
    K[0, 0] *= 1.01
    K[1, 1] *= 1.01
    path = tmp_path / "cam1.yaml"
    save_intrinsics(path, dataclasses.replace(cam1, K=K))
    dialog = _dialog(window, ())
    dialog.add_files(VIDEOS)
    dialog.set_calibration("files", 1, path)
    dialog.accept()
    assert window.spec == SourceSpec(paths=tuple(str(v) for v in VIDEOS), calibrations=(None, str(path)))
    packet = wait_for_fit(qtbot, window)
    assert packet.camera_ids == ("cam0", "cam1") and np.allclose(packet.cameras[1].K, K)
    assert not window.answers.warnings
    again = _dialog(window, ())  # opening the dialog again starts from what is playing
    assert again.tabs.currentIndex() == 1 and again.file_table.rowCount() == 2
    assert again.calibration(again.file_table, 1) == str(path) and again.calibration(again.file_table, 0) is None
    again.reject()


def test_a_session_or_a_bundled_sample_is_opened(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, start=False)
    dialog = _dialog(window, ())
    dialog.sample_box.setCurrentIndex(dialog.sample_box.findText("walk"))
    dialog._pick_sample(dialog.sample_box.currentIndex())
    dialog.accept()
    assert window.spec == SourceSpec(paths=(str(sample_session("walk")),)) and window.spec.is_session
    assert window.worker.isRunning()


def _no_camera_ticked(dialog, tmp_path):
    dialog.tabs.setCurrentIndex(0)
    return "Tick at least one camera"


def _no_camera_found(dialog, tmp_path):
    dialog.probe = lambda: ()
    dialog.refresh()
    dialog.tabs.setCurrentIndex(0)
    return "No camera was found"


def _no_file(dialog, tmp_path):
    dialog.tabs.setCurrentIndex(1)
    return "Add at least one video file"


def _missing_file(dialog, tmp_path):
    dialog.add_files([VIDEOS[0], tmp_path / "gone.avi"])
    return f"{tmp_path / 'gone.avi'}: no such file"


def _not_a_video(dialog, tmp_path):
    (tmp_path / "notes.avi").write_text("not a video")
    dialog.add_files([tmp_path / "notes.avi"])
    return "notes.avi"


def _bad_yaml(dialog, tmp_path):
    (tmp_path / "bad.yaml").write_text("not: [a calibration")
    dialog.add_files(VIDEOS)
    dialog.set_calibration("files", 0, tmp_path / "bad.yaml")
    return str(tmp_path / "bad.yaml")


def _bad_yaml_for_a_camera(dialog, tmp_path):
    dialog.check_camera(0)
    dialog.set_calibration("cameras", 0, tmp_path / "nothing.yaml")
    return f"{tmp_path / 'nothing.yaml'}: no such file"


def _wrong_size_calibration(dialog, tmp_path):
    cam0 = load_intrinsics(CALIBS[0])
    save_intrinsics(tmp_path / "hd.yaml", dataclasses.replace(cam0, width=1280, height=720))
    dialog.add_files(VIDEOS)
    dialog.set_calibration("files", 0, tmp_path / "hd.yaml")
    return "hd.yaml is for 1280x720 images, camera cam0 gives"


def _not_a_session(dialog, tmp_path):
    dialog.set_session(tmp_path)
    return f"{tmp_path}: is not a session folder"


def _no_session(dialog, tmp_path):
    dialog.set_session("")
    return "Choose a session folder"


@pytest.mark.parametrize("mistake", [_no_camera_ticked, _no_camera_found, _no_file, _missing_file, _not_a_video,
                                     _bad_yaml, _bad_yaml_for_a_camera, _wrong_size_calibration, _not_a_session,
                                     _no_session])
def test_a_mistake_is_reported_naming_the_file_and_the_capture_goes_on(qtbot, tmp_path, mistake):
    window = make_window(qtbot, tmp_path)
    worker, spec = window.worker, window.spec
    dialog = _dialog(window)
    assert dialog.session_edit.text() == str(sample_session("keyframes"))  # it starts from what is playing
    expected = mistake(dialog, tmp_path)
    dialog.accept()
    assert window.answers.warnings, "nothing was reported"
    title, text = window.answers.warnings[-1]
    assert title == "Cannot open sources" and expected in text
    assert dialog.isVisible() and dialog.spec is None  # the dialog stays open for a correction
    assert window.worker is worker and window.spec is spec and worker.isRunning()
    frames = worker.frames_done
    qtbot.waitUntil(lambda: worker.frames_done > frames, timeout=15000)
    dialog.reject()


def test_command_line_size_and_camera_fps(capsys):
    from app.cli import build_parser
    from app.main import source_spec
    args = build_parser().parse_args(["--camera", "0", "--camera", "/dev/video2", "--size", "1280x720",
                                      "--camera-fps", "15"])
    assert source_spec(args) == SourceSpec(devices=(0, "/dev/video2"), modes=(DeviceMode(1280, 720, 15.0),))
    assert source_spec(build_parser().parse_args(["--camera", "1", "--camera-fps", "60"])).modes == \
        (DeviceMode(None, None, 60.0),)
    assert source_spec(build_parser().parse_args(["--camera", "1"])).modes == ()
    for bad, words in ((["--size", "12x"], ("--size", "WIDTHxHEIGHT", "'12x'")),
                       (["--camera-fps", "0"], ("--camera-fps", "positive", "'0'"))):
        with pytest.raises(SystemExit) as exit_:
            build_parser().parse_args(["--camera", "0"] + bad)
        err = capsys.readouterr().err
        assert exit_.value.code == 2 and all(w in err for w in words), err
    with pytest.raises(ValueError, match="apply to live cameras"):
        source_spec(build_parser().parse_args(["--video", "a.avi", "--size", "640x480"]))
    from puppetcam.cli import build_parser as cli_parser
    args = cli_parser().parse_args(["app", "--camera", "0", "--size", "800x600"])
    assert source_spec(args).modes == (DeviceMode(800, 600),)


def test_a_project_made_with_live_cameras_opens_them_again_with_their_mode_and_calibration(qtbot, tmp_path,
                                                                                          fake_cameras):
    from puppetcam.model.camera import default_intrinsics
    from puppetcam.project import load_project

    spec = SourceSpec(devices=(0, "/dev/video2"), modes=(DeviceMode(64, 48, 15.0),))
    window = make_window(qtbot, tmp_path, spec=spec)
    qtbot.waitUntil(lambda: window.packet is not None, timeout=15000)
    calibrated = dataclasses.replace(default_intrinsics(64, 48), calibrated=True)
    window.packet = dataclasses.replace(window.packet, cameras=(calibrated, window.packet.cameras[1]))
    assert window.save_as(tmp_path / "live.puppetcam")
    sources = load_project(tmp_path / "live.puppetcam").sources
    assert [(s.kind, s.path, s.camera_id) for s in sources] == [("device", "0", "cam0"),
                                                                 ("device", "/dev/video2", "cam1")]
    assert all(s.mode == DeviceMode(64, 48, 15.0) for s in sources)
    other = make_window(qtbot, tmp_path, start=False)
    fake_cameras.instances.clear()
    assert other.open_project(tmp_path / "live.puppetcam")
    assert other.spec.devices == (0, "/dev/video2") and other.spec.modes == (DeviceMode(64, 48, 15.0),) * 2
    # cam0 was calibrated at this size: the project's intrinsics; cam1 had only a guess, made again
    given = other.spec.calibrations
    assert np.array_equal(given[0].K, calibrated.K) and given[0].calibrated and given[1] is None
    qtbot.waitUntil(lambda: other.packet is not None, timeout=15000)
    assert {c.device for c in fake_cameras.instances} == {0, "/dev/video2"}
    assert all(c.props.get(cv2.CAP_PROP_FPS) == 15.0 for c in fake_cameras.instances)


def test_the_app_reports_a_wrong_sample_before_opening_a_window(capsys, tmp_path):
    from puppetcam.cli import main

    assert main(["app", "--sample", "dance", "--no-layout", "--autosave-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "unknown sample recording 'dance'; the bundled ones are keyframes, walk" in err
