import json
import os

import numpy as np
import pytest

from puppetcam import FileFormatError
from puppetcam.markers.profile import profile_document
from puppetcam.project import (Project, autosave_path, load_project, recover_project, recovery_available, same_project,
                               save_project, write_autosave)
from puppetcam.project.fileformat import project_text
from puppetcam.timeline import MoveKeys, UndoStack
from project_helpers import sample_project


def test_save_load_round_trip_is_identical(tmp_path, puppet, rng):
    project = sample_project(puppet, rng)
    path = tmp_path / "walk.puppetcam"
    save_project(path, project)
    loaded = load_project(path)
    assert same_project(loaded, project)
    assert loaded.timeline.same_keys(project.timeline)  # every key bit for bit, NaNs included
    assert loaded.puppet.joint_names == puppet.joint_names
    assert all(np.array_equal(a.offset_m, b.offset_m) and np.array_equal(a.limits, b.limits)
               for a, b in zip(loaded.puppet.joints, puppet.joints))
    assert [c.camera_id for c in loaded.cameras] == ["cam0", "cam1"]
    assert np.array_equal(loaded.cameras[1].intrinsics.K, project.cameras[1].intrinsics.K)
    assert np.array_equal(loaded.cameras[1].R_cam_from_rig, project.cameras[1].R_cam_from_rig)
    assert loaded.cameras[0].R_cam_from_rig is None and loaded.rig_reference == "cam0"
    assert loaded.sources == project.sources
    assert project_text(loaded) == path.read_text()
    doc = json.loads(path.read_text())
    assert doc["format"] == "puppetcam.project" and doc["version"] == 4
    assert loaded.fps == 24.0 and loaded.cameras[0].calibration_file == "/abs/calib/cam0.yaml"
    assert profile_document(loaded.colour_profile) == profile_document(project.colour_profile)
    assert loaded.colour_profile.saturation_min == 0.4
    assert loaded.timeline[2].review == "markers missing in cam1: l_wrist" and loaded.timeline[1].review == ""


def test_a_version_1_file_opens_with_the_new_fields_at_their_defaults(tmp_path, puppet, rng):
    path = _saved(tmp_path, puppet, rng)
    doc = json.loads(path.read_text())
    doc["version"] = 1
    for field in ("fps", "colour_profile"):
        del doc[field]
    del doc["cameras"][0]["calibration_file"]
    del doc["timeline"]["keys"][2]["review"]
    path.write_text(json.dumps(doc))
    loaded = load_project(path)
    assert loaded.fps == 30.0 and loaded.colour_profile is None and loaded.cameras[0].calibration_file is None
    assert all(k.review == "" for k in loaded.timeline.keys) and len(loaded.timeline) == 6


def test_an_edited_project_saves_its_edits(tmp_path, puppet, rng):
    project = sample_project(puppet, rng)
    UndoStack(project.timeline).push(MoveKeys(1, 0.55))
    path = tmp_path / "p.puppetcam"
    save_project(path, project)
    assert load_project(path).timeline.index_at(0.55) == 1


def _fail_replace(*args, **kwargs):
    raise OSError("simulated crash before the rename")


class _HalfWriter:
    """Writes half of what it is given, then fails: a disk that fills up mid-save."""

    def __init__(self, fh):
        self.fh = fh

    def write(self, data):
        self.fh.write(data[: len(data) // 2])
        raise OSError("simulated: no space left on device")

    def __getattr__(self, name):
        return getattr(self.fh, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.fh.close()
        return False


@pytest.mark.parametrize("failure", ["write", "fsync", "replace"])
def test_an_interrupted_save_leaves_the_previous_file_intact(tmp_path, puppet, rng, monkeypatch, failure):
    path = tmp_path / "p.puppetcam"
    project = sample_project(puppet, rng)
    save_project(path, project)
    before = path.read_bytes()
    UndoStack(project.timeline).push(MoveKeys(0, 0.1))
    import puppetcam.fileio as fileio

    if failure == "replace":
        monkeypatch.setattr(fileio.os, "replace", _fail_replace)
    elif failure == "fsync":
        def bad_fsync(fd):
            raise OSError("simulated: I/O error on fsync")
        monkeypatch.setattr(fileio.os, "fsync", bad_fsync)
    else:
        real_fdopen = os.fdopen
        monkeypatch.setattr(fileio.os, "fdopen", lambda fd, mode: _HalfWriter(real_fdopen(fd, mode)))
    with pytest.raises(OSError, match="simulated"):
        save_project(path, project)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.puppetcam"]  # no temporary file left behind
    assert load_project(path).timeline.index_at(0.0) == 0


def test_autosave_and_recovery(tmp_path, puppet, rng):
    path = tmp_path / "p.puppetcam"
    project = sample_project(puppet, rng)
    save_project(path, project)
    assert not recovery_available(path)
    UndoStack(project.timeline).push(MoveKeys(2, 0.95))
    auto = write_autosave(path, project)
    assert auto == autosave_path(path) and auto.name == "p.puppetcam.autosave"
    assert recovery_available(path)
    recovered = recover_project(path)
    assert same_project(recovered, project) and recovered.timeline.index_at(0.95) is not None
    assert load_project(path).timeline.index_at(0.95) is None  # the project file itself is untouched
    save_project(path, recovered)
    assert not auto.exists() and not recovery_available(path)


def _saved(tmp_path, puppet, rng):
    path = tmp_path / "p.puppetcam"
    save_project(path, sample_project(puppet, rng))
    return path


@pytest.mark.parametrize("keep", [0.0, 0.1, 0.5, 0.97])
def test_truncated_files_are_refused_by_name(tmp_path, puppet, rng, keep):
    path = _saved(tmp_path, puppet, rng)
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(FileFormatError, match="empty|truncated") as info:
        load_project(path)
    assert str(path) in str(info.value)


def _edit(path, change):
    doc = json.loads(path.read_text())
    change(doc)
    path.write_text(json.dumps(doc))


CORRUPTIONS = {
    "newer version": (lambda d: d.update(version=5), "version", "newer puppetcam"),
    "a zero frame rate": (lambda d: d.update(fps=0), "fps", "must be in"),
    "a text frame rate": (lambda d: d.update(fps="24"), "fps", "must be a number"),
    "a broken colour profile": (lambda d: d["colour_profile"].update(saturation_min=3), "colour_profile.saturation_min",
                                "must be a number"),
    "a profile for another puppet": (lambda d: d["colour_profile"]["colours"][0].update(joints=["tail"]),
                                     "colour_profile", "tail"),
    "a review that is not text": (lambda d: d["timeline"]["keys"][0].update(review=3), "timeline.keys[0].review",
                                  "must be a string"),
    "not a project": (lambda d: d.update(format="puppetcam.rig"), "format", "not a puppetcam project"),
    "a key without a joint": (lambda d: d["timeline"]["keys"][3]["q_wxyz"].pop("l_hip"),
                              "timeline.keys[3].q_wxyz", "missing"),
    "a non-unit quaternion": (lambda d: d["timeline"]["keys"][2]["q_wxyz"].update(l_hip=[1, 1, 0, 0]),
                              "timeline.keys[2]", "unit quaternions"),
    "a bad interpolation": (lambda d: d["timeline"]["keys"][1].update(interpolation="cubic"),
                            "timeline.keys[1].interpolation", "must be one of"),
    "a text time": (lambda d: d["timeline"]["keys"][4].update(time_s="1.6"), "timeline.keys[4].time_s",
                    "must be a number"),
    "two keys at one time": (lambda d: d["timeline"]["keys"][5].update(time_s=0.4), "timeline.keys[5].time_s",
                             "two keys"),
    "a hinge angle missing": (lambda d: d["timeline"]["keys"][0]["hinge_rad"].pop("r_knee"),
                              "timeline.keys[0].hinge_rad", "hinge joints"),
    "a broken puppet": (lambda d: d["puppet"]["joints"][3].update(dof="slider"), "puppet.joints[3]", "dof"),
    "a bad camera": (lambda d: d["cameras"][1].update(K=[[0, 0, 0], [0, 0, 0], [0, 0, 1]]), "cameras[1]",
                     "focal"),
    "no timeline": (lambda d: d.pop("timeline"), "timeline", "missing"),
    "a reflected camera": (lambda d: d["cameras"][1].update(R_cam_from_rig=[[1, 0, 0], [0, 1, 0], [0, 0, -1]]),
                           "cameras[1].R_cam_from_rig", "is not a rotation matrix: determinant -1, a reflection"),
    "a sheared world frame": (lambda d: d["world"].update(R_world_from_cam=[[1, 0.5, 0], [0, -1, 0], [0, 0, -1]]),
                              "world.R_world_from_cam", "is not a rotation matrix: orthonormality error"),
}


@pytest.mark.parametrize("name", list(CORRUPTIONS))
def test_malformed_files_name_the_file_and_field(tmp_path, puppet, rng, name):
    change, field, problem = CORRUPTIONS[name]
    path = _saved(tmp_path, puppet, rng)
    _edit(path, change)
    with pytest.raises(FileFormatError) as info:
        load_project(path)
    message = str(info.value)
    assert str(path) in message and field in info.value.field and problem in message, message


def test_missing_and_non_json_files(tmp_path):
    with pytest.raises(FileFormatError, match="no such project file"):
        load_project(tmp_path / "nope.puppetcam")
    bad = tmp_path / "bad.puppetcam"
    bad.write_text('{"format": "puppetcam.project", oops}')
    with pytest.raises(FileFormatError, match="not valid JSON at line 1"):
        load_project(bad)


def test_project_values_are_checked(puppet, rng):
    project = sample_project(puppet, rng)
    with pytest.raises(ValueError, match="rig_reference"):
        Project(project.puppet_definition, cameras=project.cameras, rig_reference="cam9")


def test_a_puppet_not_from_its_file_is_embedded_from_its_values(tmp_path, puppet, rng):
    import dataclasses

    from puppetcam.model import puppet_from_dict
    from puppetcam.project import definition_from_puppet

    # the same figure renamed in memory: its file no longer describes it, so the values are embedded
    renamed = dataclasses.replace(puppet, name="renamed", _index={})
    doc = definition_from_puppet(renamed)
    rebuilt = puppet_from_dict(doc)
    assert rebuilt.name == "renamed" and rebuilt.joint_names == puppet.joint_names
    for a, b in zip(rebuilt.joints, puppet.joints):
        assert np.allclose(a.limits, b.limits, atol=1e-12) and np.array_equal(a.offset_m, b.offset_m)
    project = Project(doc, timeline=None)
    save_project(tmp_path / "r.puppetcam", project)
    assert same_project(load_project(tmp_path / "r.puppetcam"), project)


def test_cameras_from_a_rig_calibration(tmp_path, puppet):
    from puppetcam.calibration.rig_file import RigCalibration, RigCamera
    from puppetcam.project import cameras_from_rig
    from puppetcam.synth.problems import pinhole

    rig = RigCalibration("a", (RigCamera("a", np.eye(3), np.zeros(3), pinhole()),
                               RigCamera("b", np.eye(3), np.array([0.5, 0.0, 0.0]), pinhole(800, 600, 700.0))))
    cams, reference = cameras_from_rig(rig)
    project = Project.for_puppet(puppet, cameras=cams, rig_reference=reference)
    save_project(tmp_path / "c.puppetcam", project)
    loaded = load_project(tmp_path / "c.puppetcam")
    assert loaded.rig_reference == "a" and loaded.cameras[1].t_cam_from_rig[0] == 0.5
    assert loaded.cameras[1].intrinsics.width == 800


def test_live_camera_sources_keep_their_device_and_mode(tmp_path, puppet, rng):
    from puppetcam.capture import DeviceMode
    from puppetcam.project import SourceEntry

    project = sample_project(puppet, rng)
    project.sources = (SourceEntry("device", "0", "cam0", DeviceMode(1280, 720, 30.0)),
                       SourceEntry("device", "/dev/video2", "cam1", DeviceMode(fourcc=None)),
                       SourceEntry("device", "4", "cam2"))
    save_project(tmp_path / "live.puppetcam", project)
    loaded = load_project(tmp_path / "live.puppetcam")
    assert loaded.sources == project.sources
    assert loaded.sources[0].mode.size == (1280, 720) and loaded.sources[1].mode.fourcc is None
    doc = json.loads((tmp_path / "live.puppetcam").read_text())
    doc["sources"][0]["mode"]["width"] = "wide"
    (tmp_path / "bad.puppetcam").write_text(json.dumps(doc))
    with pytest.raises(FileFormatError) as info:
        load_project(tmp_path / "bad.puppetcam")
    assert info.value.field == "sources[0].mode.width" and "must be an integer" in str(info.value)
    doc["sources"][0]["mode"].update(width=1280, height=None)
    (tmp_path / "bad.puppetcam").write_text(json.dumps(doc))
    with pytest.raises(FileFormatError, match="sources\\[0\\].*width and height"):
        load_project(tmp_path / "bad.puppetcam")
    with pytest.raises(ValueError, match="only a device source has a mode"):
        SourceEntry("video", "a.avi", "cam0", DeviceMode(640, 480))


def test_a_snapshot_keeps_the_keys_of_its_moment(puppet, rng):
    from puppetcam.timeline import DeleteKeys

    project = sample_project(puppet, rng)
    snap = project.snapshot()
    before = project.timeline.keys
    UndoStack(project.timeline).push(DeleteKeys([0, 1]))
    project.fps = 12.0
    assert snap.timeline.same_keys(before) and len(project.timeline) == len(before) - 2
    assert snap.fps == 24.0 and snap.cameras is project.cameras  # frozen values are shared, not copied


def test_each_camera_keeps_its_own_colours(tmp_path, puppet, rng):
    from puppetcam.markers import default_profile

    project = sample_project(puppet, rng)
    own = default_profile(puppet, value_min=0.25)
    own = own.with_hues([c.hue_deg + 3.0 for c in own.colours])
    project.camera_colour_profiles = {"cam1": own}
    path = tmp_path / "colours.puppetcam"
    save_project(path, project)
    loaded = load_project(path)
    assert same_project(loaded, project) and set(loaded.camera_colour_profiles) == {"cam1"}
    assert profile_document(loaded.profile_for("cam1")) == profile_document(own)
    assert profile_document(loaded.profile_for("cam0")) == profile_document(project.colour_profile)
    assert profile_document(loaded.profile_for("cam9")) == profile_document(project.colour_profile)
    # a profile for another puppet, in one camera's entry, is named by that entry
    doc = json.loads(path.read_text())
    doc["camera_colour_profiles"]["cam1"]["colours"][0]["joints"] = ["tail"]
    path.write_text(json.dumps(doc))
    with pytest.raises(FileFormatError) as info:
        load_project(path)
    assert info.value.field.startswith("camera_colour_profiles.cam1") and "tail" in str(info.value)
    with pytest.raises(ValueError, match="cam1"):
        project.camera_colour_profiles = {"cam1": default_profile(puppet).__class__(own.colours[:3])}


def test_a_version_2_file_opens_with_one_profile_for_every_camera(tmp_path, puppet, rng):
    path = _saved(tmp_path, puppet, rng)
    doc = json.loads(path.read_text())
    doc["version"] = 2
    del doc["camera_colour_profiles"]
    path.write_text(json.dumps(doc))
    loaded = load_project(path)
    assert loaded.camera_colour_profiles == {} and loaded.colour_profile.saturation_min == 0.4
    assert loaded.profile_for("cam1") is loaded.colour_profile
