"""Tools > Calibrate camera (ChArUco): views collected from a playing video of rendered board views, the
calibration recovering the known camera, saving, using it for the camera, errors, closing mid-detection."""

import math
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "calibration"))

from app.threads.board_feedback import Detection, ViewCollector  # noqa: E402
from app.dialogs.camera_calibration import default_calibration_path  # noqa: E402
from puppetcam.pipeline.sources import SourceSpec  # noqa: E402
from app_helpers import make_window  # noqa: E402
from calib_scene import CHARUCO, K_TRUE, SIZE, views  # noqa: E402
from puppetcam.calibration.board import save_board_json  # noqa: E402
from puppetcam.calibration.intrinsics import BoardDetector, view_features, calibrate_views, coverage  # noqa: E402
from puppetcam.calibration.yaml_io import load_intrinsics  # noqa: E402

REPEAT = 3  # frames per rendered view: the board held still for 0.1 s at 30 fps


@pytest.fixture(scope="module")
def board_video(tmp_path_factory):
    """A PNG sequence (30 fps) of 25 rendered views of CHARUCO, each held for REPEAT frames, and the board's
    JSON description."""
    root = tmp_path_factory.mktemp("board_video")
    folder = root / "cam0"
    folder.mkdir()
    k = 0
    for image, _, _ in views(CHARUCO, 25, 1):
        for _ in range(REPEAT):
            cv2.imwrite(str(folder / f"frame_{k:04d}.png"), image, [cv2.IMWRITE_PNG_COMPRESSION, 1])
            k += 1
    save_board_json(CHARUCO, root / "board.json")
    return folder, root / "board.json"


def _window(qtbot, tmp_path, folder, **kw):
    spec = SourceSpec(paths=(str(folder),))
    return make_window(qtbot, tmp_path, spec=spec, opener=spec.open, pace=True, **kw)


def _dialog(qtbot, window):
    window.actions["calibrate_camera"].trigger()
    dialog = window.camera_calibration
    qtbot.addWidget(dialog)
    assert dialog.isVisible() and not dialog.isModal()
    return dialog


def _detection(view, loops=0):
    feats = view_features([view], SIZE)[0] if view.n else None
    return Detection(view.frame_index, loops, None, SIZE, view, feats, 1.0)


def test_views_collect_while_playing_and_the_calibration_recovers_the_camera(qtbot, tmp_path, board_video):
    folder, board_json = board_video
    window = _window(qtbot, tmp_path, folder)
    dialog = _dialog(qtbot, window)
    assert dialog.board.describe() in dialog.board_label.text()  # the project's default board to start with
    qtbot.waitUntil(lambda: window.packet is not None and dialog.camera_id == "cam0", timeout=10000)
    assert dialog.choose_board(board_json) and dialog.board == CHARUCO
    assert CHARUCO.describe() in dialog.board_label.text()
    qtbot.waitUntil(lambda: len(dialog.collector) >= 15, timeout=15000)  # taken automatically, no clicks
    assert dialog.views_bar.value() == len(dialog.collector) or dialog.views_bar.value() == 20
    assert "board found" in dialog.status.text() and "views collected" in dialog.status.text()
    assert dialog.feedback.done > 0 and dialog.latest.elapsed_ms > 0
    dialog.auto.setChecked(False)
    qtbot.waitUntil(lambda: dialog.latest is not None and dialog.latest.view.n > 0)
    n = len(dialog.collector)
    assert dialog.take_view() and len(dialog.collector) == n + 1

    assert dialog.calibrate()
    assert dialog.busy.isVisible() or dialog.result is not None
    qtbot.waitUntil(lambda: dialog.result is not None and dialog._calibration is None, timeout=10000)
    assert not dialog.busy.isVisible()
    K = dialog.result.intrinsics.K
    assert K[0, 0] == pytest.approx(K_TRUE[0, 0], rel=0.01) and K[1, 1] == pytest.approx(K_TRUE[1, 1], rel=0.01)
    assert abs(K[0, 2] - K_TRUE[0, 2]) < 3 and abs(K[1, 2] - K_TRUE[1, 2]) < 3
    assert "RMS reprojection error" in dialog.result_label.text() and "fx" in dialog.result_label.text()

    path = dialog.save(tmp_path / "cam0.yaml")
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    assert np.allclose(fs.getNode("camera_matrix").mat(), K) and fs.getNode("image_width").real() == SIZE[0]
    fs.release()
    assert np.allclose(load_intrinsics(path).K, K)

    old_worker = window.worker
    assert dialog.use()
    assert window.worker is not old_worker and window.spec.calibrations == (str(path),)

    def restarted():
        p = window.packet
        assert p is not None and p.cameras[0].calibrated and np.allclose(p.cameras[0].K, K)
    qtbot.waitUntil(restarted, timeout=10000)
    frames = dialog.feedback.done
    qtbot.waitUntil(lambda: dialog.feedback.done > frames)  # still listening after the restart
    dialog.close()
    assert not dialog.feedback.isRunning()


def test_use_before_saving_writes_beside_the_autosave(qtbot, tmp_path, board_video):
    folder, _ = board_video
    window = _window(qtbot, tmp_path, folder)
    dialog = _dialog(qtbot, window)
    dialog.set_board(CHARUCO)
    det = BoardDetector(CHARUCO)
    dialog.collector.size = SIZE
    for i, (image, _, _) in enumerate(views(CHARUCO, 25, 1)[:12]):
        assert dialog.collector.add(_detection(det.detect(image, i)))
    dialog.result_camera = "cam0"
    dialog.result = calibrate_views(dialog.collector.views, SIZE, CHARUCO, warn=False)
    assert dialog.use()
    path = Path(window.spec.calibrations[0])
    assert path.parent == tmp_path / "autosave" / "calibrations" and path.name.startswith("cam0-")
    assert np.allclose(load_intrinsics(path).K, dialog.result.intrinsics.K)
    window.document.path = tmp_path / "shot.puppetcam"
    assert default_calibration_path(window, "cam1") == tmp_path / "shot.cam1.calib.yaml"


def test_too_few_views_and_bad_files_are_reported(qtbot, tmp_path, board_video):
    folder, _ = board_video
    window = _window(qtbot, tmp_path, folder)
    dialog = _dialog(qtbot, window)
    assert dialog.calibrate()
    qtbot.waitUntil(lambda: dialog._calibration is None)
    title, text = window.answers.warnings[-1]
    assert title == "Calibration failed" and "at least 4 views" in text
    assert dialog.result is None and dialog.calibrate_button.isEnabled() and not dialog.use_button.isEnabled()

    bad = tmp_path / "board.json"
    bad.write_text('{"format": "puppetcam.board", "version": 1, "squares_x": 2}')
    assert not dialog.choose_board(bad) and window.answers.warnings[-1][0] == "Cannot load board"

    found = [BoardDetector(CHARUCO).detect(image, i) for i, (image, _, _) in enumerate(views(CHARUCO, 25, 1)[:5])]
    dialog.result, dialog.result_camera = calibrate_views(found, SIZE, CHARUCO, warn=False), "cam0"
    (tmp_path / "a_file").write_text("")
    for target in (tmp_path / "a_file" / "cam0.yaml", tmp_path / "cam0.txt"):
        assert dialog.save(target) is None
        assert window.answers.warnings[-1][0] == "Cannot save calibration"
    worker = window.worker
    assert not dialog.use(tmp_path / "a_file" / "cam0.yaml") and window.worker is worker


def test_the_dialog_closes_cleanly_mid_detection(qtbot, tmp_path, board_video):
    folder, _ = board_video
    window = _window(qtbot, tmp_path, folder)
    dialog = _dialog(qtbot, window)
    big = cv2.resize(views(CHARUCO, 25, 1)[0][0], (3200, 2400))  # a detection that takes a while
    dialog.feedback.submit(big, 0, 0, dialog._tag)
    qtbot.waitUntil(lambda: dialog.feedback.busy, timeout=5000)
    dialog.close()
    assert dialog._closed and not dialog.feedback.isRunning() and not dialog.isVisible()
    done = dialog.feedback.done
    qtbot.wait(200)  # frames go on being shown; the closed dialog no longer looks at them
    assert dialog.feedback.done == done and window.worker.isRunning()
    assert window.camera_calibration is dialog
    again = _dialog(qtbot, window)  # the menu opens a fresh one
    assert again is not dialog and again.feedback.isRunning()
    window.close()
    qtbot.waitUntil(lambda: again._closed)  # closing the window closes the dialog and ends its thread
    assert not again.feedback.isRunning()


def test_the_sample_puppet_session_has_no_board(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path)
    dialog = _dialog(qtbot, window)
    qtbot.waitUntil(lambda: dialog.latest is not None, timeout=15000)
    assert dialog.status.text().startswith("no board found")
    assert dialog.guide.text().startswith("no board found") and len(dialog.collector) == 0
    assert dialog.camera.count() == len(window.packet.camera_ids) == 2
    dialog.camera.setCurrentText("cam1")
    assert dialog.latest is None
    qtbot.waitUntil(lambda: dialog.latest is not None, timeout=15000)
    assert dialog.latest.tag == ("cam1", dialog.board) and not dialog.take_view()


def test_the_collector_takes_new_steady_views_and_guides():
    shots = views(CHARUCO, 25, 1)
    det = BoardDetector(CHARUCO)
    col = ViewCollector(CHARUCO)
    first = _detection(det.detect(shots[0][0], 0))
    assert col.offer(first, None) == (False, pytest.approx(math.nan, nan_ok=True))  # not known to be still yet
    held = _detection(det.detect(shots[0][0], 1))
    taken, motion = col.offer(held, first)
    assert taken and motion == 0.0 and len(col) == 1
    assert not col.offer(_detection(det.detect(shots[0][0], 2)), held)[0]  # the same view again
    assert "move the board to the uncovered corners" in col.guidance(held, 0.0)
    moved = _detection(det.detect(shots[1][0], 3))
    taken, motion = col.offer(moved, held)
    assert not taken and motion > 20 and col.guidance(moved, motion) == "hold still"
    assert col.guidance(_detection(det.detect(np.zeros((480, 640), np.uint8))), math.nan).startswith("no board")
    for i, (image, _, _) in enumerate(shots[1:]):
        col.add(_detection(det.detect(image, i)))
    assert col.hit_grid().mean() == pytest.approx(coverage(col.views, SIZE)) == pytest.approx(col.coverage())
    assert col.max_tilt_deg() > 30 and len(col) >= 20
    assert col.guidance(held, 0.0) == "enough views: press Calibrate"
