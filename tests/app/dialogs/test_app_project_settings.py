"""The project's settings from the window: frame rate, colour profile, cameras' calibration files, the layout."""

import dataclasses

import pytest
from PyQt6.QtCore import QSettings

from app.open_project import Document
from app.main_window import MainWindow
from app.dialogs.project_settings import load_colour_profile, scale_selection, set_fps, use_profile
from app_helpers import Answers, make_window, wait_for_fit
from puppetcam.markers import default_profile, save_profile
from puppetcam.markers.profile import profile_document
from puppetcam.project import load_project


def test_the_frame_rate_is_an_undoable_project_edit_that_is_saved(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, start=False)
    assert window.fps == 30.0 and not window.document.dirty
    assert set_fps(window, 24.0)
    assert window.fps == 24.0 and window.timeline.fps == 24.0 and window.document.dirty
    assert window.timeline.snap(0.51) == pytest.approx(12 / 24)
    window.actions["undo"].trigger()
    assert window.fps == 30.0 and window.timeline.fps == 30.0
    window.actions["redo"].trigger()
    assert window.save_as(tmp_path / "shot.puppetcam")
    assert load_project(tmp_path / "shot.puppetcam").fps == 24.0
    assert not set_fps(window, 24.0)  # no change, no edit
    assert not set_fps(window, -5.0) and window.answers.warnings[-1][0] == "Frame rate"
    assert window.fps == 24.0


def test_a_project_opened_brings_its_frame_rate(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, start=False)
    set_fps(window, 12.0)
    window.save_as(tmp_path / "a.puppetcam")
    other = make_window(qtbot, tmp_path, start=False)
    assert other.open_project(tmp_path / "a.puppetcam")
    assert other.fps == 12.0 and other.timeline.fps == 12.0


def test_the_colour_profile_is_saved_with_the_project_and_used_when_it_is_opened(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path)
    wait_for_fit(qtbot, window)
    puppet = window.document.project.puppet
    learned = default_profile(puppet, saturation_min=0.35)
    assert use_profile(window, learned)
    assert window.profile is learned and window.worker.profile is learned and window.document.dirty
    window.actions["undo"].trigger()
    assert window.profile is None and window.worker.profile is not learned  # the puppet's colours again
    window.actions["redo"].trigger()
    assert window.save_as(tmp_path / "colours.puppetcam")
    saved = load_project(tmp_path / "colours.puppetcam").colour_profile
    assert profile_document(saved) == profile_document(learned)
    other = make_window(qtbot, tmp_path)
    wait_for_fit(qtbot, other)
    assert other.open_project(tmp_path / "colours.puppetcam")
    qtbot.waitUntil(lambda: other.worker.profile.saturation_min == 0.35, timeout=10000)
    wait_for_fit(qtbot, other)


def test_loading_a_colour_profile_file_and_refusing_bad_ones(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, start=False)
    puppet = window.document.project.puppet
    good = tmp_path / "colours.json"
    save_profile(good, default_profile(puppet, value_min=0.3))
    assert load_colour_profile(window, good)
    assert window.profile.value_min == 0.3 and window.document.undo.count() == 1
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "puppetcam.colours", "version": 1}')
    assert not load_colour_profile(window, bad)
    title, text = window.answers.warnings[-1]
    assert "Cannot load colour profile" in title and str(bad) in text and "area_px" in text
    assert not load_colour_profile(window, tmp_path / "nope.json")
    assert "nope.json" in window.answers.warnings[-1][1]
    assert window.profile.value_min == 0.3 and window.document.undo.count() == 1  # unchanged


def test_the_cameras_calibration_files_are_recorded_when_saving(qtbot, tmp_path):
    from app.dialogs.calibration_files import load_camera_calibration
    from puppetcam.calibration.yaml_io import load_intrinsics, save_intrinsics
    from puppetcam.data import sample_session

    window = make_window(qtbot, tmp_path)
    wait_for_fit(qtbot, window)
    cam1 = load_intrinsics(sample_session("keyframes") / "cam1.calib.yaml")
    K = cam1.K.copy()
    K[0, 0] *= 1.02
    path = tmp_path / "cam1.yaml"
    save_intrinsics(path, dataclasses.replace(cam1, K=K))
    assert load_camera_calibration(window, "cam1", path)
    qtbot.waitUntil(lambda: window.packet is not None and window.packet.cameras[1].K[0, 0] == K[0, 0],
                    timeout=15000)
    assert window.save_as(tmp_path / "calibrated.puppetcam")
    cams = load_project(tmp_path / "calibrated.puppetcam").cameras
    assert cams[1].calibration_file == str(path.resolve()) and cams[1].intrinsics.K[0, 0] == K[0, 0]
    assert cams[0].calibration_file is None or "cam0" in cams[0].calibration_file
    path.unlink()  # reopened where the file is gone: the project's own intrinsics are used
    other = make_window(qtbot, tmp_path, start=False)
    assert other.open_project(tmp_path / "calibrated.puppetcam")
    qtbot.waitUntil(lambda: other.packet is not None and other.packet.cameras[1].K[0, 0] == K[0, 0],
                    timeout=15000)
    wait_for_fit(qtbot, other)


def test_the_window_layout_is_kept_between_runs(qtbot, tmp_path):
    settings = QSettings(str(tmp_path / "layout.ini"), QSettings.Format.IniFormat)

    def open_window():
        answers = Answers()
        window = MainWindow(Document(autosave_dir=tmp_path / "autosave"), confirm=answers.confirm,
                            inform=answers.inform, pace=False, isolate=False, settings=settings)
        qtbot.addWidget(window, before_close_func=lambda w: w.stop_capture())
        window.show()
        return window

    first = open_window()
    first.status_dock.setFloating(True)
    first.view3d_dock.hide()
    first.close()
    second = open_window()
    assert second.layout_keeper.restored
    assert second.status_dock.isFloating() and not second.view3d_dock.isVisible()
    second.actions["reset_layout"].trigger()
    assert not second.status_dock.isFloating() and second.view3d_dock.isVisible()


def test_scale_selection_from_the_menu_is_one_undoable_edit(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path)
    wait_for_fit(qtbot, window)
    window.worker.set_paused(True)
    window.answers.yes = True
    for t in (0.0, 1.0, 2.0):
        window.timeline.set_playhead(t)
        assert window.capture_key()
    n_edits = window.document.undo.count()
    window.timeline.select([0.0, 1.0])
    assert scale_selection(window, 50.0)
    assert list(window.document.project.timeline.times) == pytest.approx([0.0, 0.5, 1.5])
    assert window.document.undo.count() == n_edits + 1
    window.actions["undo"].trigger()
    assert list(window.document.project.timeline.times) == pytest.approx([0.0, 1.0, 2.0])


def test_the_window_follows_the_projects_events_not_a_callback(qtbot, tmp_path):
    """Whoever changes the project (a script, an undo), the timeline and the tracker follow; a project that was
    replaced (File > New) no longer drives the window."""
    window = make_window(qtbot, tmp_path)
    wait_for_fit(qtbot, window)
    project = window.document.project
    project.fps = 48.0
    assert window.timeline.fps == 48.0 and window.timeline.snap(0.26) == pytest.approx(12 / 48)
    learned = default_profile(project.puppet, saturation_min=0.4)
    project.camera_colour_profiles = {"cam1": learned}
    assert window.worker.camera_profiles == {"cam1": learned}
    assert window.worker.profiles_for(("cam0", "cam1"))[1] is learned
    window.new_project()
    assert window.document.project is not project
    project.fps = 10.0
    assert window.timeline.fps == window.document.project.fps != 10.0
