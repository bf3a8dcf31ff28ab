"""The scripting side of replay: what a path argument may be, and the report's project."""

from pathlib import Path

import pytest

from puppetcam.data import sample_session
from puppetcam.pipeline import open_sources, replay
from puppetcam.pipeline.outputs import write_outputs
from puppetcam.project import load_project, project_document


@pytest.mark.parametrize("given", [str, Path, lambda p: [str(p)], lambda p: (p,)])
def test_a_session_given_as_one_path_or_a_list_is_one_session(given):
    _, cams, ids = open_sources(given(sample_session("keyframes")))
    assert ids == ("cam0", "cam1") and len(cams) == 2


def test_a_bare_string_is_never_read_as_its_characters():
    video = str(sample_session("keyframes") / "cam0.avi")
    _, cams, ids = open_sources(video, calibrations=str(sample_session("keyframes") / "cam0.calib.yaml"))
    assert ids == ("cam0",) and cams[0] is not None and cams[0].width == 640


@pytest.mark.parametrize("bad, field", [(3, "paths"), ([sample_session("walk"), 3], r"paths\[1\]")])
def test_what_is_not_a_path_is_refused_by_name(bad, field):
    with pytest.raises(ValueError, match=field):
        open_sources(bad)


def test_calibrations_that_are_not_paths_are_refused_by_name():
    with pytest.raises(ValueError, match=r"calibrations\[0\]"):
        open_sources(sample_session("walk"), calibrations=[1.5, None])


def test_the_reports_project_has_the_cameras_sources_and_keys_write_outputs_saves(puppet, tmp_path):
    report = replay(sample_session("keyframes"), puppet)
    project = report.to_project(name="take")
    assert [c.camera_id for c in project.cameras] == ["cam0", "cam1"]
    assert [c.intrinsics for c in project.cameras] == list(report.cameras)
    assert [(s.kind, s.path) for s in project.sources] == [("session", str(sample_session("keyframes").resolve()))]
    assert project.timeline is report.timeline and project.name == "take"
    paths = write_outputs(report, tmp_path, name="take")
    assert project_document(load_project(paths["project"])) == project_document(project)


def test_videos_become_one_source_per_camera(puppet):
    folder = sample_session("keyframes")
    report = replay([folder / "cam0.avi", folder / "cam1.avi"], puppet, keys="nth", nth=30,
                    calibrations=[folder / "cam0.calib.yaml", None])
    project = report.to_project(fps=24)
    assert [(s.kind, s.camera_id) for s in project.sources] == [("video", "cam0"), ("video", "cam1")]
    assert project.fps == 24.0 and len(project.cameras) == 2
    # the calibration file each camera was tracked with is kept (a guess has none)
    assert [c.calibration_file for c in project.cameras] == [str((folder / "cam0.calib.yaml").resolve()), None]


def test_the_saved_project_keeps_the_frame_rate_and_calibrations(puppet, tmp_path):
    folder = sample_session("keyframes")
    calibs = [folder / "cam0.calib.yaml", folder / "cam1.calib.yaml"]
    report = replay(folder, puppet, calibrations=calibs)
    paths = write_outputs(report, tmp_path, name="take", fps=24.0)
    saved = load_project(paths["project"])
    assert saved.fps == 24.0  # the frame rate the animation files were written at, not the default 30
    assert [c.calibration_file for c in saved.cameras] == [str(p.resolve()) for p in calibs]
    session_own = replay(folder, puppet, keys="nth", nth=45).to_project()
    assert [c.calibration_file for c in session_own.cameras] == [None, None]  # the session names its own
