"""A project's relative source paths are relative to the project file's folder, wherever the app was started from:
opened, recovered, or looked for when they are gone. The current directory holds a decoy at the same relative path,
so a path resolved against it would open the wrong recording."""

import shutil

import pytest

from puppetcam.pipeline.sources import SourceSpec
from app_helpers import make_window, wait_for_fit
from puppetcam.capture import DeviceMode
from puppetcam.data import sample_session
from puppetcam.model import default_puppet
from puppetcam.project import Project, SourceEntry, save_project, write_autosave
from puppetcam.project.document import resolve_source


@pytest.fixture
def layout(tmp_path, monkeypatch):
    """proj/shot.puppetcam with its recording in proj/recordings/take1 (the keyframes sample), and the app started
    from elsewhere/, which has recordings/take1 too: the walk sample."""
    proj, elsewhere = tmp_path / "proj", tmp_path / "elsewhere"
    shutil.copytree(sample_session("keyframes"), proj / "recordings" / "take1")
    shutil.copytree(sample_session("walk"), elsewhere / "recordings" / "take1")
    monkeypatch.chdir(elsewhere)
    return proj, elsewhere


def _project(sources):
    return Project.for_puppet(default_puppet(), name="shot", sources=sources)


def test_opening_a_project_from_another_folder_plays_its_own_recording(qtbot, tmp_path, layout):
    proj, elsewhere = layout
    path = proj / "shot.puppetcam"
    save_project(path, _project([SourceEntry("session", "recordings/take1")]))
    window = make_window(qtbot, tmp_path, start=False)
    assert window.open_project(path)
    assert window.spec.paths == (str(proj / "recordings" / "take1"),)
    wait_for_fit(qtbot, window, timeout=60000)
    assert not any("not there" in m for m in window.messages)


def test_a_relative_project_path_and_videos_up_a_folder(qtbot, tmp_path, layout):
    """The project file named relative to the current directory, its videos with '..': both from its folder."""
    proj, elsewhere = layout
    (elsewhere / "sub").mkdir()
    save_project(elsewhere / "sub" / "shot.puppetcam", _project(
        [SourceEntry("video", f"../../proj/recordings/take1/cam{c}.avi", f"cam{c}") for c in (0, 1)]))
    window = make_window(qtbot, tmp_path, start=False)
    assert window.open_project("sub/shot.puppetcam")
    assert window.spec.paths == tuple(str(elsewhere / "sub" / f"../../proj/recordings/take1/cam{c}.avi")
                                      for c in (0, 1))
    wait_for_fit(qtbot, window, timeout=60000)


def test_a_recovered_project_resolves_its_sources_the_same_way(qtbot, tmp_path, layout):
    proj, _ = layout
    path = proj / "shot.puppetcam"
    project = _project([SourceEntry("session", "recordings/take1")])
    save_project(path, project)
    write_autosave(path, project)
    window = make_window(qtbot, tmp_path, start=False)
    assert window.open_project(path, recover=True)
    assert window.spec.paths == (str(proj / "recordings" / "take1"),)


def test_a_recording_missing_beside_the_project_is_named_not_taken_from_the_current_folder(qtbot, tmp_path, layout):
    proj, elsewhere = layout
    (proj / "alone").mkdir()
    path = proj / "alone" / "shot.puppetcam"  # no recordings/take1 beside it; the decoy is in the current folder
    save_project(path, _project([SourceEntry("session", "recordings/take1")]))
    window = make_window(qtbot, tmp_path, start=False)
    assert window.open_project(path)
    assert window.worker is None and window.spec is None
    assert any(f"not there: {proj / 'alone' / 'recordings' / 'take1'}" in m for m in window.messages)


def test_resolve_source_joins_only_relative_recordings_to_the_project_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rel = SourceEntry("video", "clips/a.avi", "cam0")
    assert resolve_source(rel, tmp_path / "p" / "x.puppetcam").path == str(tmp_path / "p" / "clips" / "a.avi")
    assert resolve_source(rel, "p/x.puppetcam").path == str(tmp_path / "p" / "clips" / "a.avi")
    assert resolve_source(rel, None) == rel  # a project with no file yet: as given
    absolute = SourceEntry("session", str(tmp_path / "take"))
    assert resolve_source(absolute, tmp_path / "p" / "x.puppetcam") == absolute
    for device in (SourceEntry("device", "0", "cam0"), SourceEntry("device", "video2", "cam0", DeviceMode(640, 480))):
        assert resolve_source(device, tmp_path / "p" / "x.puppetcam") == device
    resolved = resolve_source(SourceEntry("images", "frames", "cam1"), tmp_path / "x.puppetcam")
    assert (resolved.kind, resolved.camera_id) == ("images", "cam1")


def test_from_entries_without_a_project_file_keeps_the_paths_as_given(tmp_path, monkeypatch):
    shutil.copytree(sample_session("keyframes"), tmp_path / "take1")
    monkeypatch.chdir(tmp_path)
    entries = [SourceEntry("session", "take1")]
    assert SourceSpec.from_entries(entries).paths == ("take1",)
    assert SourceSpec.from_entries(entries, tmp_path / "sub" / "p.puppetcam") is None  # not beside that file
