"""Faults never take the app down: a camera that fails mid-session, a worker error, sources that end."""

import pytest

from app.worker import CaptureWorker
from app_helpers import make_window, wait_for_fit
from puppetcam.calibration.yaml_io import load_intrinsics
from puppetcam.capture import FaultySource, MultiCapture, VideoFileSource
from puppetcam.cli.demo import SAMPLES_DIR
from puppetcam.model import default_puppet

SESSION = SAMPLES_DIR / "keyframes"


def faulty_opener(fault="fail"):
    def opener():
        cam0 = VideoFileSource(SESSION / "cam0.avi", camera_id="cam0")
        cam1 = FaultySource(VideoFileSource(SESSION / "cam1.avi", camera_id="cam1"), fault, after=10, times=None,
                            reopen_failures=1000)
        cams = [load_intrinsics(SESSION / f"cam{c}.calib.yaml") for c in (0, 1)]
        return MultiCapture([cam0, cam1]), cams, ("cam0", "cam1")
    return opener


@pytest.mark.parametrize("fault", ["fail", "raise"])
def test_a_camera_failing_mid_session_shows_a_message_and_capture_goes_on(qtbot, tmp_path, fault):
    window = make_window(qtbot, tmp_path, opener=faulty_opener(fault))
    wait_for_fit(qtbot, window)
    qtbot.waitUntil(lambda: any("camera cam1" in m for m in window.messages), timeout=10000)
    qtbot.waitUntil(lambda: window.packet.status[1].state in ("disconnected", "lost"), timeout=10000)
    assert window.camera_views["cam1"].fault  # the view says so in red
    assert window.status_panel.cameras.text().count("cam1") == 1
    seen = window.packet.index
    qtbot.waitUntil(lambda: window.packet.index > seen + 5, timeout=10000)  # cam0 keeps going
    assert window.packet.pictures[1] is None and window.packet.pictures[0] is not None
    assert window.worker.isRunning() and window.isVisible()


def test_an_error_in_the_worker_is_shown_not_a_crash(qtbot, tmp_path):
    def broken():
        raise RuntimeError("the capture card caught fire")
    window = make_window(qtbot, tmp_path, opener=broken)
    qtbot.waitUntil(lambda: bool(window.answers.warnings), timeout=5000)
    title, text = window.answers.warnings[0]
    assert title == "Capture error" and "caught fire" in text
    assert any("capture stopped" in m for m in window.messages)
    assert window.isVisible()
    assert not window.capture_key()  # no frame: refused, still no crash


def test_sources_that_end_without_looping_say_so(qtbot):
    from app.sources import SourceSpec
    worker = CaptureWorker(SourceSpec.sample().open, default_puppet(), loop=False, pace=False)
    with qtbot.waitSignal(worker.ended, timeout=20000):
        worker.start()
    worker.wait(5000)
    assert worker.take_latest().index == 89 and worker.frames_done == 90


def test_looping_files_start_again_and_seek_moves_to_a_frame(qtbot):
    from app.sources import SourceSpec
    worker = CaptureWorker(SourceSpec.sample().open, default_puppet(), pace=False)
    worker.start()
    try:
        qtbot.waitUntil(lambda: worker.take_latest() is not None and worker.take_latest().loops >= 1, timeout=20000)
        worker.set_paused(True)
        qtbot.wait(100)
        worker.seek(40)
        qtbot.waitUntil(lambda: worker.take_latest().index == 40, timeout=10000)
        qtbot.wait(100)
        assert worker.take_latest().index == 40  # paused: stays on the frame sought
    finally:
        worker.stop()
    assert not worker.isRunning()


def test_solving_in_a_separate_process_gives_fits_and_stops_cleanly(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, isolate=True, pace=True)
    packet = wait_for_fit(qtbot, window, timeout=60000)
    assert packet.pictures[0].width() == 640 and packet.fit.result.rms_px < 2.0
    solver = window.worker._solver
    proc = solver._proc
    assert proc.is_alive()
    window.stop_capture()
    assert not proc.is_alive()


def test_stopping_while_the_solver_process_starts_is_clean(qtbot):
    from app.sources import SourceSpec
    worker = CaptureWorker(SourceSpec.sample().open, default_puppet(), isolate=True)
    worker.start()
    qtbot.wait(200)
    worker.stop()
    assert not worker.isRunning() and worker._solver is None


def test_a_lost_camera_is_announced_once_per_change_not_every_frame(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, opener=faulty_opener("fail"))
    qtbot.waitUntil(lambda: window.packet is not None and window.packet.status[1].state == "lost", timeout=15000)
    seen = window.packet.index
    qtbot.waitUntil(lambda: window.packet.index > seen + 10, timeout=10000)
    about_cam1 = [m for m in window.messages if "camera cam1" in m]
    assert 1 <= len(about_cam1) <= 5  # disconnected (and retried) then lost: a handful, not one per frame
