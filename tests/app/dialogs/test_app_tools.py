"""Tools: colour calibration (clicking each marker, the mask preview, the tracker taking the profile), auto keys
on holds, loading a camera calibration."""

import dataclasses

import numpy as np
import pytest
from PyQt6.QtCore import QPointF

from app.dialogs.colour_calibration import ColourCalibrationDialog, calibrate_colours, image_to_widget, widget_to_image
from app.dialogs.calibration_files import load_camera_calibration
from app_helpers import make_window, mouse, wait_for_fit, wheel
from puppetcam.calibration.yaml_io import load_intrinsics, save_intrinsics
from puppetcam.data import sample_session
from puppetcam.markers import MarkerDetector, default_profile, load_profile


def _truth_clicks(dialog):
    """Where the markers are in the dialog's frame: the default detector's finds (the sample's colours are the
    puppet's, so this is the ground truth the user would click)."""
    det = MarkerDetector(default_profile(dialog.puppet), dialog.joints).detect(dialog.image)
    return {j: tuple(det.points_px[m]) for m, j in enumerate(dialog.joints) if det.found[m]}


def _error_px(detection, truth, joints):
    """Mean distance of the detections from the true centres (a marker not found counts 10 px)."""
    return float(np.mean([np.linalg.norm(detection.points_px[m] - truth[j]) if detection.found[m] else 10.0
                          for m, j in enumerate(joints) if j in truth]))


def _click(qtbot, view, xy):
    pos = image_to_widget(view, xy)
    mouse(view, "press", pos.x(), pos.y())
    mouse(view, "release", pos.x(), pos.y())


def _shifted_base(puppet):
    """A profile whose hues are off by 8 degrees (a webcam's shift): calibration must bring them back."""
    base = default_profile(puppet)
    return base.with_hues([c.hue_deg + 8.0 for c in base.colours])


def test_clicks_map_through_zoom_and_pan(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path)
    wait_for_fit(qtbot, window)
    dialog = ColourCalibrationDialog(dict(zip(window.packet.camera_ids, window.packet.images)),
                                     window.document.project.puppet, default_profile(window.document.project.puppet))
    qtbot.addWidget(dialog)
    dialog.show()
    view = dialog.view
    qtbot.waitUntil(lambda: view.width() > 200)
    wheel(view, 100, 80, steps=3)
    mouse(view, "press", 50, 50)
    mouse(view, "move", 80, 70)
    mouse(view, "release", 80, 70)  # a drag pans, it does not pick
    assert dialog.current_joint == dialog.joints[0] and view.zoom > 1.0
    xy = (321.0, 207.0)
    got = widget_to_image(view, image_to_widget(view, xy))
    assert got == pytest.approx(xy)
    assert widget_to_image(view, QPointF(-5, -5)) is None


def test_colour_calibration_recovers_a_working_profile(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path)
    wait_for_fit(qtbot, window)
    window.worker.set_paused(True)
    puppet = window.document.project.puppet
    window.profile = _shifted_base(puppet)  # what the tracker would be using before calibration
    window.worker.set_profile(window.profile)
    window.worker.set_paused(False)
    seen = {}

    def click_through(dialog):
        qtbot.addWidget(dialog)
        dialog.show()
        qtbot.waitUntil(lambda: dialog.view.width() > 200)
        dialog.view.zoom = 1.6  # clicks go through the zoom
        truth = _truth_clicks(dialog)
        assert len(truth) >= 14
        before = MarkerDetector(dialog.base, dialog.joints).detect(dialog.image)
        while dialog.current_joint is not None:
            j = dialog.current_joint
            if j in truth and widget_to_image(dialog.view, image_to_widget(dialog.view, truth[j])) is not None \
                    and dialog.view.rect().contains(image_to_widget(dialog.view, truth[j]).toPoint()):
                _click(qtbot, dialog.view, truth[j])
                assert dialog.current_joint != j, f"the click on {j} was refused: {dialog.result_label.text()}"
            else:
                dialog.skip_button.click()  # hidden or off screen in this view
        seen.update(camera=dialog.camera_id, before=_error_px(before, truth, dialog.joints), after=_error_px(dialog.detection, truth, dialog.joints),
                    found=int(dialog.detection.found.sum()), mask=int((dialog.detection.label_mask > 0).sum()),
                    clicked=len(dialog.positions))
        assert dialog.mask_view.image is not None
        saved = dialog.save(tmp_path / "colours.json")
        back = load_profile(saved)  # the file rounds hues to 1/1000 degree
        assert [c.joints for c in back.colours] == [c.joints for c in dialog.profile.colours]
        assert [c.hue_deg for c in back.colours] == pytest.approx([c.hue_deg for c in dialog.profile.colours],
                                                                  abs=1e-3)
        dialog.accept()

    profile = calibrate_colours(window, dialog_hook=click_through)
    # the learned colours are that camera's own; the others keep the shared profile
    cam = seen["camera"]
    assert profile is not None and window.document.project.camera_colour_profiles == {cam: profile}
    assert window.document.project.profile_for(cam) is profile and window.profile is not profile
    assert seen["found"] >= 14 and seen["mask"] > 0 and seen["clicked"] >= 10
    # the shifted hues label only part of each marker (the centres lean), the learned ones the whole of it
    assert seen["after"] < 0.5 * seen["before"], seen
    c = list(window.packet.camera_ids).index(cam)
    qtbot.waitUntil(lambda: window.worker._solver is not None
                    and window.worker._solver.profiles[c] is profile, timeout=10000)
    window.document.undo.undo()  # the camera's colours are an undoable edit
    assert window.document.project.camera_colour_profiles == {}
    qtbot.waitUntil(lambda: window.worker._solver.profiles[c] is window.profile, timeout=10000)
    window.document.undo.redo()
    image = window.packet.images[c]  # a later frame (markers may be occluded in it): as good as the true colours
    truth = MarkerDetector(default_profile(puppet), puppet.marker_names).detect(image).found.sum()
    assert MarkerDetector(profile, puppet.marker_names).detect(image).found.sum() >= truth - 1


def test_cancelled_colour_calibration_leaves_the_profile(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path)
    wait_for_fit(qtbot, window)
    before = window.worker.profile

    def click_one_then_cancel(dialog):
        qtbot.addWidget(dialog)
        dialog.show()
        truth = _truth_clicks(dialog)
        j = dialog.current_joint
        assert dialog.pick(*truth[j])
        assert dialog.profile != dialog.base or dialog.positions
        dialog.back_button.click()
        assert not dialog.positions and dialog.current_joint == j
        dialog.reject()

    assert calibrate_colours(window, dialog_hook=click_one_then_cancel) is None
    assert window.worker.profile is before and window.profile is None
    assert not window.worker._new_profiles


def test_a_click_off_any_marker_is_refused(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path)
    wait_for_fit(qtbot, window)
    images = dict(zip(window.packet.camera_ids, window.packet.images))
    dialog = ColourCalibrationDialog(images, window.document.project.puppet,
                                     default_profile(window.document.project.puppet))
    qtbot.addWidget(dialog)
    j = dialog.current_joint
    assert not dialog.pick(2.0, 2.0)  # the background corner
    assert dialog.current_joint == j and "saturated" in dialog.result_label.text()


def test_no_frame_no_calibration(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, start=False)
    assert calibrate_colours(window, dialog_hook=lambda d: pytest.fail("no dialog without a frame")) is None
    assert window.answers.warnings


def test_auto_key_on_holds_makes_keys_while_playing_and_undo_removes_them(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, pace=True)
    wait_for_fit(qtbot, window)
    tl = window.document.project.timeline
    window.step_box.setValue(1.0)
    window.actions["auto_key"].setChecked(True)
    qtbot.waitUntil(lambda: len(tl) >= 4, timeout=20000)  # the sample holds four poses in its 3 s
    assert window.packet.loops <= 1  # one key per hold: four in the first pass (the last one closed by the loop)
    window.actions["auto_key"].setChecked(False)
    n = len(tl)
    assert window.auto_keys.keys_made == n
    assert list(tl.times) == pytest.approx([float(i) for i in range(n)])
    assert all(np.isfinite(k.rms_px) for k in tl.keys)
    assert window.document.undo.count() == n
    qtbot.wait(300)
    assert len(tl) == n  # off means off
    while window.document.undo.canUndo():
        window.actions["undo"].trigger()
    assert len(tl) == 0


def test_auto_key_never_keys_a_failed_fit(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path)
    packet = wait_for_fit(qtbot, window)
    window.stop_capture()
    window.auto_keys.set_enabled(True)
    failed = dataclasses.replace(packet.fit, failed=True, reason="test")
    for i in range(40):  # a long "hold" of failed fits
        fit = dataclasses.replace(failed, index=i, time_s=i / 30.0)
        assert window.auto_keys.feed(dataclasses.replace(packet, fit=fit, index=i)) == []
    assert len(window.document.project.timeline) == 0
    good = [dataclasses.replace(packet.fit, index=i, time_s=i / 30.0) for i in range(40)]
    for i, fit in enumerate(good):
        window.auto_keys.feed(dataclasses.replace(packet, fit=fit, index=i))
    window.auto_keys.feed(dataclasses.replace(packet, loops=packet.loops + 1))  # the source starting over ends it
    assert len(window.document.project.timeline) == 1


def test_auto_key_flags_a_doubtful_hold_for_review(qtbot, tmp_path):
    from puppetcam.pipeline.review import WARN, assess

    window = make_window(qtbot, tmp_path)
    wait_for_fit(qtbot, window)
    puppet = window.document.project.puppet

    def doubtful():
        assert assess(window.packet.fit, puppet).level == WARN
    qtbot.waitUntil(doubtful, timeout=15000)  # the sample has occluded markers in many frames
    packet = window.packet
    window.stop_capture()
    window.auto_keys.set_enabled(True)
    for i in range(40):  # the same doubtful fit held for 40 frames
        fit = dataclasses.replace(packet.fit, index=i, time_s=i / 30.0)
        window.auto_keys.feed(dataclasses.replace(packet, fit=fit, index=i))
    window.auto_keys.feed(dataclasses.replace(packet, loops=packet.loops + 1))
    tl = window.document.project.timeline
    assert len(tl) == 1 and tl[0].review == assess(packet.fit, puppet).text
    assert "flagged for review" in window.messages[-1]


def test_loading_a_camera_calibration_restarts_with_it(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path)
    wait_for_fit(qtbot, window)
    old_worker = window.worker
    cam1 = load_intrinsics(sample_session("keyframes") / "cam1.calib.yaml")
    K = cam1.K.copy()
    K[0, 0] *= 1.01
    K[1, 1] *= 1.01
    path = tmp_path / "cam1.yaml"
    save_intrinsics(path, dataclasses.replace(cam1, K=K))
    assert window.actions["load_calibration"].text().startswith("Load camera")
    assert load_camera_calibration(window, "cam1", path)
    assert window.worker is not old_worker and window.worker.isRunning()
    assert window.spec.calibrations == (None, str(path))

    def restarted():
        p = window.packet
        assert p is not None and np.allclose(p.cameras[1].K, K) and not p.fit.failed
    qtbot.waitUntil(restarted, timeout=15000)
    assert np.allclose(window.packet.cameras[0].K,
                       load_intrinsics(sample_session("keyframes") / "cam0.calib.yaml").K)


@pytest.mark.parametrize("content", [None, "not: [a calibration", "%YAML:1.0\n---\nfoo: 1\n"])
def test_a_bad_calibration_file_is_reported_and_the_capture_goes_on(qtbot, tmp_path, content):
    window = make_window(qtbot, tmp_path)
    wait_for_fit(qtbot, window)
    worker, spec = window.worker, window.spec
    path = tmp_path / "bad.yaml"
    if content is not None:
        path.write_text(content)
    assert not load_camera_calibration(window, "cam0", path)
    assert window.answers.warnings and "Cannot load calibration" in window.answers.warnings[-1][0]
    assert window.worker is worker and window.spec is spec and worker.isRunning()
    frames = worker.frames_done
    qtbot.waitUntil(lambda: worker.frames_done > frames)


def test_a_calibration_for_another_image_size_is_refused(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path)
    wait_for_fit(qtbot, window)
    cam0 = load_intrinsics(sample_session("keyframes") / "cam0.calib.yaml")
    path = tmp_path / "hd.yaml"
    save_intrinsics(path, dataclasses.replace(cam0, width=1280, height=720))
    worker = window.worker
    assert not load_camera_calibration(window, "cam0", path)
    assert "1280x720" in window.answers.warnings[-1][1] and window.worker is worker


def test_the_solver_process_takes_a_new_profile_and_goes_on(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, isolate=True)
    wait_for_fit(qtbot, window, timeout=60000)
    puppet = window.document.project.puppet
    profile = default_profile(puppet).with_hues([c.hue_deg + 1.0 for c in default_profile(puppet).colours])
    window.worker.set_profile(profile)
    qtbot.waitUntil(lambda: not window.worker._new_profiles)
    done = window.worker.frames_done
    qtbot.waitUntil(lambda: window.worker.frames_done > done + 5, timeout=15000)
    assert not window.packet.fit.failed and window.worker.profile is profile
