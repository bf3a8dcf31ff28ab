"""The app on a sample session: frames with fits arrive, keys are captured, undone and redone."""

import numpy as np
import pytest

from app_helpers import make_window, wait_for_fit


@pytest.fixture
def window(qtbot, tmp_path):
    return make_window(qtbot, tmp_path)


def test_sample_session_shows_fits_in_every_view(qtbot, window):
    packet = wait_for_fit(qtbot, window)
    assert packet.camera_ids == ("cam0", "cam1")
    assert set(window.camera_views) == {"cam0", "cam1"}
    qtbot.waitUntil(lambda: all(v.image is not None and v.paints > 0 for v in window.camera_views.values()))
    view = window.camera_views["cam0"]
    assert view.source_size == (640, 480)
    # the worker scales pictures to the view's display size, which follows the window's layout (a view still
    # being laid out under load gets a smaller one): at most the frame's size, at the frame's aspect
    w, h = view.image.width(), view.image.height()
    assert 0 < w <= 640 and abs(w / h - 640 / 480) < 0.02
    assert "RMS" in window.status_panel.summary.text()
    assert window.view3d.live is not None and np.isfinite(window.view3d.live).all()
    assert window.worker.isRunning()


def test_capture_keys_then_undo_and_redo(qtbot, window):
    wait_for_fit(qtbot, window)
    tl = window.document.project.timeline
    window.step_box.setValue(0.5)
    for _ in range(3):
        assert window.capture_key()
    assert list(tl.times) == pytest.approx([0.0, 0.5, 1.0])
    assert window.timeline.playhead == pytest.approx(1.5)
    assert all(np.isfinite(k.rms_px) and k.source_frames for k in tl.keys)
    assert window.document.dirty
    window.actions["undo"].trigger()
    assert len(tl) == 2
    window.actions["redo"].trigger()
    assert list(tl.times) == pytest.approx([0.0, 0.5, 1.0])
    while window.document.undo.canUndo():
        window.document.undo.undo()
    assert len(tl) == 0 and not window.document.dirty


def test_capture_at_an_existing_key_replaces_it(qtbot, window):
    wait_for_fit(qtbot, window)
    tl = window.document.project.timeline
    window.step_box.setValue(0.0)
    window.capture_key()
    first = tl[0]
    qtbot.waitUntil(lambda: window.packet.index != first.source_frames[0])
    window.capture_key()
    assert len(tl) == 1 and tl[0] != first
    window.timeline.select([0.0])
    assert window.replace_key()
    assert len(tl) == 1
    assert window.document.undo.count() == 3


def test_a_bad_fit_is_never_keyed_silently(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, start=False)
    assert not window.capture_key()  # no frame at all: refused with a message
    assert window.answers.warnings and "Cannot capture" in window.answers.warnings[-1][0]
    assert len(window.document.project.timeline) == 0


def test_a_doubtful_fit_asks_first_and_no_means_no_key(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, yes=False)
    wait_for_fit(qtbot, window)
    from puppetcam.pipeline.review import WARN, assess

    def doubtful():
        assert assess(window.packet.fit, window.document.project.puppet).level == WARN
    qtbot.waitUntil(doubtful, timeout=15000)  # the sample has occluded markers in many frames
    window.worker.set_paused(True)
    qtbot.wait(100)
    assert not window.capture_key()
    assert window.answers.questions
    assert len(window.document.project.timeline) == 0
    window.answers.yes = True
    assert window.capture_key()
    assert len(window.document.project.timeline) == 1
    key = window.document.project.timeline[0]  # keyed on the animator's word, and flagged on the timeline
    assert key.review == assess(window.packet.fit, window.document.project.puppet).text and key.review
