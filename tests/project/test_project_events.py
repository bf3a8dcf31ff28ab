"""The project is evented like its timeline: setting a setting tells the subscribers what changed."""

import pytest

from puppetcam.markers import default_profile
from puppetcam.project import CameraEntry, Project, ProjectChange, SourceEntry, WorldFrame
from puppetcam.model import default_intrinsics


@pytest.fixture
def project(puppet):
    return Project.for_puppet(puppet, name="p")


def test_each_setting_sends_one_change_with_old_and_new(project, puppet):
    seen = []
    project.subscribe(seen.append)
    profile = default_profile(puppet)
    cams = (CameraEntry("cam0", default_intrinsics(640, 480)),)
    project.fps = 24
    project.colour_profile = profile
    project.camera_colour_profiles = {"cam0": profile}
    project.cameras = cams
    project.sources = (SourceEntry("video", "/x/cam0.avi", "cam0"),)
    project.world = WorldFrame("cam0")
    assert [c.attribute for c in seen] == ["fps", "colour_profile", "camera_colour_profiles", "cameras", "sources",
                                           "world"]
    assert seen[0] == ProjectChange("fps", 30.0, 24.0)
    assert seen[1].old is None and seen[1].new is profile
    assert seen[3].new == cams and project.cameras == cams
    assert {c.attribute for c in seen} == set(Project.EVENTED)


def test_setting_the_same_value_sends_nothing_and_a_refused_value_neither(project):
    seen = []
    project.subscribe(seen.append)
    project.fps = 30.0
    with pytest.raises(ValueError, match="fps"):
        project.fps = -1
    with pytest.raises(ValueError, match="camera ids must be unique"):
        project.cameras = (CameraEntry("a", default_intrinsics(64, 48)), CameraEntry("a", default_intrinsics(64, 48)))
    with pytest.raises(ValueError, match="world"):
        project.world = "cam0"
    assert seen == [] and project.fps == 30.0 and project.cameras == ()


def test_unsubscribe_and_the_snapshot_has_no_observers(project):
    seen = []
    stop = project.subscribe(seen.append)
    snap = project.snapshot()
    snap.fps = 12
    assert seen == []
    stop()
    project.fps = 25
    assert seen == []


def test_the_timeline_and_the_project_share_one_event_mechanism(project):
    from puppetcam.events import Observable

    assert isinstance(project, Observable) and isinstance(project.timeline, Observable)


def test_check_setting_refuses_without_changing_or_telling(project):
    seen = []
    project.subscribe(seen.append)
    project.check_setting("fps", 24)
    with pytest.raises(ValueError, match="fps"):
        project.check_setting("fps", 0)
    with pytest.raises(ValueError, match="attribute"):
        project.check_setting("name", "x")
    assert seen == [] and project.fps == 30.0
