"""Puppet file version 2 (issue 14): marker offsets and radii, the writer, and the kinematics with offsets."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from puppetcam import FileFormatError
from puppetcam.model import (DEFAULT_MARKER_RADIUS_M, Skeleton, load_puppet, marker_positions, puppet_to_dict,
                             same_puppet, save_puppet)
from puppetcam.model.rotations import matrix_from_axis_angle
from puppetcam.synth.problems import random_pose

MANNEQUIN = Path(__file__).resolve().parents[2] / "calib" / "puppets" / "mannequin.toml"
V1 = MANNEQUIN.read_text()
V2 = V1.replace("version = 1", "version = 2\nmarker_radius_m = 0.006", 1).replace(
    'name = "l_elbow"', 'name = "l_elbow"\nmarker_offset_m = [0.0, -0.004, 0.009]\nmarker_radius_m = 0.0075', 1)


def _offsets(puppet, rng, scale=0.01):
    """Random offsets for every marker, about ``scale`` metres long."""
    return rng.normal(scale=scale, size=(len(puppet.marker_joints), 3))


def test_a_version_1_file_reads_with_markers_at_the_centres(puppet):
    assert "version = 1" in V1
    assert np.array_equal(puppet.marker_offsets_m, np.zeros((15, 3)))
    assert np.all(puppet.marker_radii_m == DEFAULT_MARKER_RADIUS_M)
    assert puppet.marker_radius_m == DEFAULT_MARKER_RADIUS_M
    assert puppet.rigid_root_markers() == (0, 1, 2, 3, 6, 9, 12)


def test_a_version_2_file_reads_offsets_and_radii(tmp_path):
    path = tmp_path / "v2.toml"
    path.write_text(V2)
    p = load_puppet(path)
    elbow = p.joints[p.index("l_elbow")]
    assert elbow.marker_offset_m.tolist() == [0.0, -0.004, 0.009] and elbow.marker_radius_m == 0.0075
    assert p.joints[p.index("r_elbow")].marker_radius_m == 0.006  # the file's default
    assert p.marker_radius_m == 0.006
    assert not elbow.marker_offset_m.flags.writeable


@pytest.mark.parametrize("text, expected", [
    (V2.replace("marker_radius_m = 0.0075", "marker_radius_m = -0.001"),
     "joints[4] (l_elbow).marker_radius_m: must be positive"),
    (V2.replace("marker_offset_m = [0.0, -0.004, 0.009]", "marker_offset_m = [0.0, -4.0, 0.009]"),
     "joints[4] (l_elbow).marker_offset_m: a list [0.0, -4.0, 0.009] is 4 m from the joint's centre"),
    (V2.replace("marker_offset_m = [0.0, -0.004, 0.009]", "marker_offset_m = [0.0, 0.009]"),
     "joints[4] (l_elbow).marker_offset_m"),
    (V2.replace("marker_offset_m = [0.0, -0.004, 0.009]", "marker_offset_m = [0.0, nan, 0.0]"),
     "joints[4] (l_elbow).marker_offset_m[1]"),
    (V2.replace("marker_radius_m = 0.006", "marker_radius_m = 0", 1), "marker_radius_m: must be a number in"),
    (V2.replace("version = 2", "version = 1", 1), "marker_radius_m: unknown field"),
    (V1.replace('name = "l_elbow"', 'name = "l_elbow"\nmarker_radius_m = 0.01', 1),
     "joints[4] (l_elbow).marker_radius_m: a version 2 field: set version = 2"),
    (V2.replace("version = 2", "version = 2\nmarker_size = 3", 1), "marker_size: unknown field"),
    (V2.replace('sigma_deg = 60.0\nmarker = true\ncolour_hex = "#00e5ff"',
                'sigma_deg = 60.0\nmarker = false\ncolour_hex = "#00e5ff"', 1),
     "joints[4] (l_elbow).marker_offset_m: only a joint with marker = true takes this field"),
])
def test_bad_marker_fields_name_the_field(tmp_path, text, expected):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(FileFormatError) as info:
        load_puppet(path)
    assert str(path) in str(info.value) and expected in str(info.value), str(info.value)


def test_save_round_trips_exactly(tmp_path, puppet, rng):
    changed = puppet.with_marker_offsets(_offsets(puppet, rng)).with_marker_radii(
        {"l_wrist": 0.0041, "head": 0.011}).with_bone_offsets(
        {"l_elbow": [0.001, -0.0612345678901, 0.0003], "r_knee": [0.0, -0.0801, 0.002]})
    for p in (puppet, changed, changed.scaled(1.37)):
        path = tmp_path / "p.toml"
        save_puppet(p, path)
        back = load_puppet(path)
        assert same_puppet(back, p)
        save_puppet(back, tmp_path / "again.toml")  # and the text is stable
        assert (tmp_path / "again.toml").read_text() == path.read_text()
    assert "version = 2" in path.read_text()


def test_round_trip_of_a_tilted_hinge_axis(tmp_path):
    text = V1.replace("axis = [-1.0, 0.0, 0.0]", "axis = [-0.6, 0.3, 0.2]", 1)
    (tmp_path / "tilted.toml").write_text(text)
    p = load_puppet(tmp_path / "tilted.toml")
    save_puppet(p, tmp_path / "saved.toml")
    assert same_puppet(load_puppet(tmp_path / "saved.toml"), p)


def test_a_puppet_that_fails_the_checks_is_not_saved_and_the_old_file_stays(tmp_path, puppet):
    path = tmp_path / "p.toml"
    save_puppet(puppet, path)
    before = path.read_bytes()
    joints = list(puppet.joints)
    joints[4] = dataclasses.replace(joints[4], marker_radius_m=-1.0)  # bypassing the checked helpers
    bad = dataclasses.replace(puppet, joints=tuple(joints))
    with pytest.raises(ValueError, match=r"l_elbow\)\.marker_radius_m: must be positive"):
        save_puppet(bad, path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.toml"]  # no temporary file left


def test_the_helpers_check_their_values(puppet):
    with pytest.raises(ValueError, match=r"joints\[4\] \(l_elbow\)\.marker_offset_m: .* more than half"):
        puppet.with_marker_offsets({"l_elbow": [0.0, 0.5, 0.0]})
    with pytest.raises(ValueError, match=r"l_wrist\)\.marker_radius_m: must be positive"):
        puppet.with_marker_radii({"l_wrist": -0.002})
    with pytest.raises(ValueError, match="has no 'tail'"):
        puppet.with_marker_offsets({"tail": [0.0, 0.0, 0.0]})
    with pytest.raises(ValueError, match=r"marker_offset_m: expected 15 rows"):
        puppet.with_marker_offsets(np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"l_elbow\)\.offset_m: must be three finite"):
        puppet.with_bone_offsets({"l_elbow": [0.0, np.inf, 0.0]})
    moved = puppet.with_bone_offsets({"l_elbow": [0.0, -0.07, 0.0]})
    assert moved.joints[4].offset_m.tolist() == [0.0, -0.07, 0.0] and puppet.joints[4].offset_m[1] == -0.056
    assert moved.index("l_elbow") == 4 and moved.source == ""


def test_dict_leaves_defaults_out(puppet):
    doc = puppet_to_dict(puppet.with_marker_offsets({"l_knee": [0.0, 0.0, 0.01]}))
    entries = {e["name"]: e for e in doc["joints"]}
    assert "marker_offset_m" not in entries["l_elbow"] and entries["l_knee"]["marker_offset_m"] == [0.0, 0.0, 0.01]
    assert all("marker_radius_m" not in e for e in doc["joints"]) and doc["marker_radius_m"] == 0.008


def test_marker_positions_add_the_rotated_offset(puppet, rng):
    offsets = _offsets(puppet, rng)
    p = puppet.with_marker_offsets(offsets)
    sk = Skeleton(p)
    pose = random_pose(p, rng)
    R_world, origin = sk.forward(pose.R_local)
    expected = origin[sk.marker_joints] + np.einsum("mij,mj->mi", R_world[sk.marker_joints], offsets)
    np.testing.assert_allclose(marker_positions(p, pose), expected, atol=1e-15)
    # a marker off its joint's centre turns with the joint: bending the elbow moves the elbow marker
    elbow = p.marker_names.index("l_elbow")
    bent = np.array(pose.R_local)
    bent[p.index("l_elbow")] = bent[p.index("l_elbow")] @ matrix_from_axis_angle(p.joints[4].axis, 0.3)
    assert np.linalg.norm(sk.marker_positions(bent)[elbow] - sk.marker_positions(pose.R_local)[elbow]) > 1e-3
    assert np.array_equal(Skeleton(puppet).marker_positions(bent)[elbow],
                          Skeleton(puppet).marker_positions(pose.R_local)[elbow])


def test_marker_jacobian_with_offsets_matches_finite_differences(puppet, rng):
    p = puppet.with_marker_offsets(_offsets(puppet, rng))
    sk = Skeleton(p)
    pose = random_pose(p, rng)
    J = sk.marker_jacobian(*sk.forward(pose.R_local))
    h = 1e-6
    own = 0
    for d, (joint, axis) in enumerate(zip(sk.dof_joint, sk.dof_axis)):
        plus, minus = np.array(pose.R_local), np.array(pose.R_local)
        plus[joint] = pose.R_local[joint] @ matrix_from_axis_angle(axis, h)
        minus[joint] = pose.R_local[joint] @ matrix_from_axis_angle(axis, -h)
        numeric = (sk.marker_positions(plus) - sk.marker_positions(minus)) / (2 * h)
        np.testing.assert_allclose(J[:, d], numeric, atol=1e-8)
        own += int(np.abs(numeric[list(sk.marker_joints).index(joint)]).max() > 1e-6) if joint in sk.marker_joints \
            else 0
    assert own >= 8  # the markers of the shoulders, elbows, hips and knees move with their own joints
    # every non-zero derivative is one of the (marker, DOF) pairs
    pairs = set(zip(sk.pair_marker.tolist(), sk.pair_dof.tolist()))
    nz = {(m, d) for m, d in zip(*np.nonzero(np.abs(J).max(axis=2) > 0))}
    assert nz <= pairs


def test_offsets_change_which_markers_are_rigid_with_the_torso(puppet):
    p = puppet.with_marker_offsets({"l_shoulder": [0.0, 0.0, 0.01], "head": [0.0, 0.01, 0.0]})
    rigid = {p.marker_names[m] for m in p.rigid_root_markers()}
    assert rigid == {"pelvis", "chest", "head", "r_shoulder", "l_hip", "r_hip"}  # the head's joint is fixed
    rows, is_rigid = p.core_markers()
    assert is_rigid and p.marker_names.index("l_shoulder") not in rows
