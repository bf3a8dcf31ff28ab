"""A measured puppet (marker offsets, version 2) kept by the project file, and taken into use undoably with its
cameras and the keys solved again with them."""

import json
from dataclasses import replace

import numpy as np
import pytest

from puppetcam.model import default_intrinsics
from puppetcam.model.kinematics import pose_from_angles
from puppetcam.pipeline.remeasure import resolve_keys
from puppetcam.project import CameraEntry, Project, definition_from_puppet, load_project, save_project
from puppetcam.project.measurement import UseMeasurement, measured_cameras
from puppetcam.shots import Shot, ShotSet, solve_shots
from puppetcam.synth.proportions import random_puppet
from puppetcam.synth.selfcal import selfcal_session
from puppetcam.timeline import InsertKeys, keyframe_from_pose, keyframe_from_solve


def test_the_project_keeps_a_puppet_with_marker_offsets(tmp_path, puppet, rng):
    measured = random_puppet(puppet, rng)
    assert any(measured.off_centre_markers())
    # a puppet made from the bundled (version 1) file keeps its source; with offsets it is no longer that file
    assert puppet.source and measured.source in ("", puppet.source)
    doc = definition_from_puppet(measured)
    assert doc["version"] == 2 and any("marker_offset_m" in j for j in doc["joints"])
    path = tmp_path / "m.puppetcam"
    save_project(path, Project.for_puppet(measured))
    assert json.loads(path.read_text())["puppet"]["version"] == 2
    loaded = load_project(path).puppet
    assert np.array_equal(loaded.marker_offsets_m, measured.marker_offsets_m)
    assert np.array_equal(loaded.bone_offsets_m, measured.bone_offsets_m)
    assert np.array_equal(loaded.marker_radii_m, measured.marker_radii_m)
    # without offsets the bundled file's own (version 1) definition is kept as it was
    assert definition_from_puppet(puppet)["version"] == 1


def _project_with_keys(puppet, session, camera_ids):
    """A project of ``puppet`` with two keys from shot sets of the session's first frame-sets and one key
    without shots; its cameras the template's 60-degree guesses."""
    guess = [default_intrinsics(c.width, c.height) for c in session.cameras]
    cams = tuple(CameraEntry(cid, g) for cid, g in zip(camera_ids, guess))
    project = Project.for_puppet(puppet, cameras=cams)
    keys = []
    for n, pts in enumerate(session.points[:2]):
        shots = ShotSet(tuple(Shot(pts[0, c], cid, guess[c]) for c, cid in enumerate(camera_ids)))
        out = solve_shots(puppet, shots)  # a poor fit (the template is not the puppet), keyed all the same
        assert out.result.pose is not None
        keys.append(keyframe_from_solve(float(n), out.result).replace(shots=shots))
    keys.append(keyframe_from_pose(5.0, pose_from_angles(puppet, np.zeros(puppet.n_internal))))
    project.timeline.apply(InsertKeys(keys)._edit(project.timeline), kind="insert", text="keys")
    return project


def test_use_measurement_takes_puppet_cameras_and_keys_and_undo_restores_them(puppet):
    rng = np.random.default_rng(11)
    # markers at the joint centres: the pose solver does not model marker offsets yet (its fits of an
    # off-centre puppet are poor, so the keys would fail their fit check and be kept)
    truth = random_puppet(puppet, rng, marker_offset_m=0.0)
    session = selfcal_session(puppet, rng, frame_sets=3, cameras=2, truth=truth)
    ids = ("cam0", "cam1")
    project = _project_with_keys(puppet, session, ids)
    before_keys = project.timeline.keys
    before_cams = project.cameras
    changes = []
    project.subscribe(changes.append)

    cams = measured_cameras(project, ids, session.cameras, session.R_rig, session.t_rig, ["/x/cam0.yaml", None])
    assert cams[0].calibration_file == "/x/cam0.yaml" and cams[1].calibration_file is None
    assert np.array_equal(cams[1].R_cam_from_rig, session.R_rig[1])
    out = resolve_keys(truth, project.timeline, dict(zip(ids, session.cameras)), project.world)
    assert sorted(out.resolved) == [0.0, 1.0] and out.kept == (5.0,) and not out.failed
    # solved with the true puppet and focal lengths the keys fit better than with the template's guesses
    for t, key in out.resolved.items():
        old = before_keys[project.timeline.index_at(t)]
        assert key.rms_px < old.rms_px
        assert key.shots.cameras[0] is session.cameras[0]

    command = UseMeasurement(truth, cams, "cam0", out.resolved)
    command.do(project)
    assert np.array_equal(project.puppet.bone_offsets_m, truth.bone_offsets_m)
    assert project.timeline.puppet is project.puppet
    assert project.cameras == cams and project.rig_reference == "cam0"
    assert project.timeline[0] == out.resolved[0.0] and project.timeline[2] == before_keys[2]
    assert [c.attribute for c in changes if hasattr(c, "attribute")][:2] == ["puppet", "cameras"]

    command.undo(project)
    assert project.puppet.name == puppet.name
    assert np.array_equal(project.puppet.bone_offsets_m, puppet.bone_offsets_m)
    assert project.cameras == before_cams and project.rig_reference is None
    assert project.timeline.keys == before_keys
    command.do(project)  # redo
    assert project.timeline[1] == out.resolved[1.0]


def test_use_measurement_refuses_a_puppet_with_other_joints_and_changes_nothing(puppet, rng):
    project = Project.for_puppet(puppet)
    # a puppet whose markers differ: one fewer marker
    wrong = replace(puppet, joints=tuple(replace(j, marker=False) if n == 5 else j
                                         for n, j in enumerate(puppet.joints)))
    with pytest.raises(ValueError, match="other markers"):
        UseMeasurement(wrong, project.cameras).do(project)
    assert project.puppet.marker_names == puppet.marker_names and project.timeline.puppet is project.puppet


def test_keys_of_a_puppet_with_off_centre_markers_are_solved_with_its_offsets(puppet):
    """The solver models the markers' offsets: a key solved again with the true puppet fits to the noise and its
    pose is the true one, while the template (markers at the joint centres) does not fit these points."""
    from puppetcam.model import Skeleton

    rng = np.random.default_rng(12)
    session = selfcal_session(puppet, rng, frame_sets=2, cameras=2, noise_px=0.3)
    truth, ids = session.truth, ("cam0", "cam1")
    assert any(truth.off_centre_markers())
    project = _project_with_keys(puppet, session, ids)
    out = resolve_keys(truth, project.timeline, dict(zip(ids, session.cameras)), project.world)
    assert sorted(out.resolved) == [0.0, 1.0], out.failed
    for n, t in enumerate((0.0, 1.0)):
        key = out.resolved[t]
        assert key.rms_px < 0.6  # near the 0.3 px noise
        shots = key.shots
        template = solve_shots(puppet, shots)  # the puppet the keys were made with: no offsets, other bones
        assert not template or template.result.rms_px > 2 * key.rms_px
        # the joints' positions relative to the pelvis match the truth's pose
        true_pose = pose_from_angles(truth, session.angles[n])
        A = Skeleton(truth).forward(true_pose.R_local)[1]
        B = Skeleton(truth).forward(key.pose.R_local)[1]
        assert np.abs(A - B).max() < 0.02 * truth.height_m
