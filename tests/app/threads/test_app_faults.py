"""Faults never take the app down: a camera that fails mid-session, a worker error, sources that end, a capture
that is stopped at any moment (it stops, or says what would not).

Waits are on conditions and events with generous timeouts, never on a sleep standing in for the machine being
quick: these tests pass on a machine kept busy by other processes."""

import logging
import threading

import numpy as np
import pytest

from app.threads.solver_process import Cancelled, SolverProcess
from app.threads.capture_worker import CaptureWorker
from app_helpers import make_window, wait_for_fit
from puppetcam.calibration.yaml_io import load_intrinsics
from puppetcam.capture import FaultySource, MultiCapture, VideoFileSource
from puppetcam.data import sample_session
from puppetcam.markers import default_profile
from puppetcam.model import default_puppet

SESSION = sample_session("keyframes")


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
    from puppetcam.pipeline.sources import SourceSpec
    worker = CaptureWorker(SourceSpec.sample().open, default_puppet(), loop=False, pace=False)
    with qtbot.waitSignal(worker.ended, timeout=60000):
        worker.start()
    assert worker.wait(30000)
    assert worker.take_latest().index == 89 and worker.frames_done == 90


def test_looping_files_start_again_and_seek_moves_to_a_frame(qtbot):
    from puppetcam.pipeline.sources import SourceSpec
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


def _solver_of(worker):
    """A condition for qtbot.waitUntil: true once the worker's solver process exists (kept in ``seen``)."""
    seen = []

    def started():
        solver = worker._solver
        if solver is not None and not seen:
            seen.append(solver)
        return bool(seen)
    return started, seen


def test_stopping_while_the_solver_process_starts_is_clean(qtbot):
    """Stopped as soon as the solver process exists (still starting: importing, compiling), the worker returns
    from stop() only when its thread and the process are gone."""
    from puppetcam.pipeline.sources import SourceSpec
    worker = CaptureWorker(SourceSpec.sample().open, default_puppet(), isolate=True)
    started, seen = _solver_of(worker)
    worker.start()
    try:
        qtbot.waitUntil(started, timeout=60000)
    finally:
        assert worker.stop(wait_ms=30000)
    assert not worker.isRunning() and worker.isFinished() and worker._solver is None
    assert not seen[0]._proc.is_alive() and seen[0]._proc.exitcode is not None


def _sample_cameras():
    from puppetcam.pipeline import open_sources
    _, cams, ids = open_sources([SESSION])
    return cams, ids


def test_a_solver_process_closed_while_it_starts_is_gone(puppet):
    """close() before the process said it was ready (it reads no request until then) ends it at once."""
    cams, ids = _sample_cameras()
    solver = SolverProcess(puppet, cams, default_profile(puppet), ids, {})
    assert solver.close() is True
    assert not solver._proc.is_alive() and solver._proc.exitcode is not None
    assert solver.close() is True  # again: the same verdict, nothing to do


def test_a_stop_while_waiting_for_the_solver_to_start_is_prompt_and_clean(puppet):
    """The worker's wait for the process to start gives way to a stop (Cancelled) instead of sending it a frame it
    cannot read yet (megabytes of images: more than a pipe holds, so the send would block until it runs)."""
    cams, ids = _sample_cameras()
    cancel = threading.Event()
    solver = SolverProcess(puppet, cams, default_profile(puppet), ids, {}, cancel=cancel)
    cancel.set()
    images = [np.zeros((c.height, c.width, 3), np.uint8) for c in cams]
    with pytest.raises(Cancelled):
        solver.step(images, 0, 0.0)
    assert not solver._ready and solver.close() and not solver._proc.is_alive()


def test_a_running_solver_process_answers_then_ends_when_asked(puppet):
    cams, ids = _sample_cameras()
    solver = SolverProcess(puppet, cams, default_profile(puppet), ids, {}, start_timeout_s=300)
    try:
        fit, overlays = solver.step([np.zeros((c.height, c.width, 3), np.uint8) for c in cams], 0, 0.0)
        assert fit.failed and len(overlays) == 2  # blank images: no markers, a failed fit, still an answer
    finally:
        assert solver.close(timeout_s=120, grace_s=60)  # (the default second's grace is short on a busy machine)
    assert solver._proc.exitcode == 0  # it read the request and ended by itself


def test_the_first_frame_set_may_take_the_kernels_compile_time_the_later_ones_not(puppet):
    """On a fresh install the first frame-set compiles numba's kernels (90-100 s measured on a busy 2-core machine):
    the first answer is waited for first_answer_timeout_s, every later one answer_timeout_s."""
    cams, ids = _sample_cameras()
    solver = SolverProcess(puppet, cams, default_profile(puppet), ids, {}, answer_timeout_s=30,
                           first_answer_timeout_s=300)
    waited = []
    replies = iter([("ready", None, None)] + [("ok", "fit", ("overlays", ()))] * 3)

    def receive(timeout_s, waiting_for):
        waited.append((waiting_for, timeout_s))
        return next(replies)
    try:
        solver._receive = receive
        solver._conn = type("Pipe", (), {"send": lambda self, msg: None})()  # the requests go nowhere
        images = [np.zeros((c.height, c.width, 3), np.uint8) for c in cams]
        for k in range(3):
            assert solver.step(images, k, 0.0) == ("fit", "overlays")
    finally:
        solver._proc.kill()
        solver._proc.join(30)
    assert waited == [("start", 60.0), ("answer", 300.0), ("answer", 30.0), ("answer", 30.0)]


def test_a_worker_that_will_not_stop_says_so_and_stops_later(qtbot, caplog):
    """A thread held in its opener (a camera that hangs on open) cannot stop: stop() says so (False and a
    warning) instead of returning as if it had; once the opener returns, the thread ends."""
    from puppetcam.pipeline.sources import SourceSpec
    entered, release = threading.Event(), threading.Event()

    def hanging_opener():
        entered.set()
        assert release.wait(120)
        return SourceSpec.sample().open()
    worker = CaptureWorker(hanging_opener, default_puppet())
    worker.start()
    try:
        assert entered.wait(60)
        with caplog.at_level(logging.WARNING, logger="app.threads.capture_worker"):
            assert worker.stop(wait_ms=100) is False
        assert "capture thread did not stop within 0.1 s" in caplog.text and worker.isRunning()
    finally:
        release.set()
        assert worker.stop(wait_ms=30000)
    assert worker.isFinished()


def test_a_solver_process_that_will_not_end_is_reported(qtbot, caplog, monkeypatch):
    import app.threads.capture_worker
    from puppetcam.pipeline.sources import SourceSpec

    class Stubborn(SolverProcess):
        def close(self, timeout_s=5.0):
            super().close(timeout_s)
            return False  # as if it had survived terminate and kill
    monkeypatch.setattr(app.threads.capture_worker, "SolverProcess", Stubborn)
    worker = CaptureWorker(SourceSpec.sample().open, default_puppet(), isolate=True)
    started, seen = _solver_of(worker)
    worker.start()
    try:
        qtbot.waitUntil(started, timeout=60000)
    finally:
        with caplog.at_level(logging.WARNING, logger="app.threads.capture_worker"):
            assert worker.stop(wait_ms=30000) is False
    assert f"solver process (pid {seen[0].pid}) would not end" in caplog.text and worker.isFinished()


def test_a_lost_camera_is_announced_once_per_change_not_every_frame(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, opener=faulty_opener("fail"))
    qtbot.waitUntil(lambda: window.packet is not None and window.packet.status[1].state == "lost", timeout=15000)
    seen = window.packet.index
    qtbot.waitUntil(lambda: window.packet.index > seen + 10, timeout=10000)
    about_cam1 = [m for m in window.messages if "camera cam1" in m]
    assert 1 <= len(about_cam1) <= 5  # disconnected (and retried) then lost: a handful, not one per frame
