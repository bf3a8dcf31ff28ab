"""Save and reopen, export, autosave and recovery, through the main window."""

import json

import numpy as np
import pytest

from app_helpers import make_window, wait_for_fit
from puppetcam.project import load_project, recover_project


def _captured(qtbot, tmp_path, n=3):
    window = make_window(qtbot, tmp_path)
    wait_for_fit(qtbot, window)
    for _ in range(n):
        window.capture_key()
    return window


def test_save_then_reopen_gives_the_same_keys_cameras_and_sources(qtbot, tmp_path):
    window = _captured(qtbot, tmp_path)
    path = tmp_path / "shot.puppetcam"
    assert window.save_as(path)
    assert not window.document.dirty and "shot.puppetcam" in window.windowTitle()
    saved = load_project(path)
    assert saved.timeline.same_keys(window.document.project.timeline)
    assert [c.camera_id for c in saved.cameras] == ["cam0", "cam1"]
    assert saved.sources and saved.sources[0].kind == "session"

    other = make_window(qtbot, tmp_path, start=False)
    assert other.open_project(path)
    assert other.document.project.timeline.same_keys(saved.timeline)
    assert other.worker is not None  # the project's session plays again
    wait_for_fit(qtbot, other)
    other.actions["undo"].trigger()  # nothing to undo after opening
    assert len(other.document.project.timeline) == 3


def test_opening_a_broken_file_says_so_and_keeps_the_document(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, start=False)
    bad = tmp_path / "bad.puppetcam"
    bad.write_text('{"format": "puppetcam.project", "version": 99}')
    assert not window.open_project(bad)
    assert window.answers.warnings and "bad.puppetcam" in window.answers.warnings[-1][1]


@pytest.mark.parametrize("kind, suffix", [("bvh", ".bvh"), ("gltf", ".glb"), ("json", ".json")])
def test_export(qtbot, tmp_path, kind, suffix):
    window = _captured(qtbot, tmp_path, n=2)
    out = tmp_path / f"anim{suffix}"
    assert window.export(kind, out)
    data = out.read_bytes()
    assert len(data) > 100
    if kind == "bvh":
        assert data.startswith(b"HIERARCHY")
    elif kind == "gltf":
        assert data[:4] == b"glTF"
    else:
        assert json.loads(data)


def test_export_of_an_empty_timeline_is_refused_with_a_message(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, start=False)
    assert not window.export("bvh", tmp_path / "x.bvh")
    assert "no keys" in window.answers.warnings[-1][1]


def test_autosave_and_recovery_offered_when_opening(qtbot, tmp_path):
    window = _captured(qtbot, tmp_path, n=1)
    path = tmp_path / "shot.puppetcam"
    window.save_as(path)
    window.capture_key()  # an unsaved change...
    auto = window.autosave()  # ...autosaved, then the app "crashes"
    assert auto is not None and auto.is_file()
    keys = window.document.project.timeline.keys

    other = make_window(qtbot, tmp_path, start=False)
    assert other.open_project(path)
    assert any("autosave" in q[1] for q in other.answers.questions)
    assert other.document.project.timeline.same_keys(keys)
    assert other.document.dirty  # recovered changes are not in the file yet
    other.save()
    assert not auto.exists() and load_project(path).timeline.same_keys(keys)


def test_untitled_project_autosaves_in_the_autosave_folder(qtbot, tmp_path):
    window = _captured(qtbot, tmp_path, n=1)
    assert window.document.path is None
    auto = window.autosave()
    assert auto.parent == tmp_path / "autosave"
    assert window.document.recovery_available(None)


def test_the_timed_autosave_writes_a_snapshot_in_the_background(qtbot, tmp_path, monkeypatch):
    import threading

    from puppetcam.project import autosave as autosave_module

    window = _captured(qtbot, tmp_path, n=2)
    path = tmp_path / "shot.puppetcam"
    window.save_as(path)
    window.capture_key()
    keys = window.document.project.timeline.keys
    release, writers = threading.Event(), []
    original = autosave_module.write_autosave

    def slow_write(target, project):  # a long timeline: the GUI goes on while it is written
        writers.append(threading.current_thread())
        release.wait(5)
        return original(target, project)
    monkeypatch.setattr("app.open_project.write_autosave", slow_write)
    assert window.document.autosave_in_background()
    assert not window.document.autosave_in_background()  # one at a time
    window.timeline.set_playhead(5.0)
    window.capture_key()  # an edit while the snapshot is being written is not in it
    with qtbot.waitSignal(window.document.autosaved, timeout=5000) as blocker:
        release.set()
    auto = blocker.args[0]
    assert writers[0] is not threading.main_thread()
    assert recover_project(path).timeline.same_keys(keys) and auto.is_file()
    assert any("autosaved" in m for m in window.messages)
    window.save()  # waits for any autosave, then removes it
    assert not auto.exists() and len(load_project(path).timeline) == len(keys) + 1


def test_new_project_after_a_change_asks_first(qtbot, tmp_path):
    window = _captured(qtbot, tmp_path, n=1)
    assert window.new_project()
    assert window.answers.questions[-1][0] == "Unsaved changes"
    assert len(window.document.project.timeline) == 0
    assert [c.camera_id for c in window.document.project.cameras] == ["cam0", "cam1"]
    assert np.isfinite(window.document.project.cameras[0].intrinsics.K).all()
    assert window.timeline.timeline is window.document.project.timeline  # widgets rebound to the new document
