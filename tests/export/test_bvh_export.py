import numpy as np
import pytest

from puppetcam.export.bvh import bvh_document, euler_tracks, format_bvh, write_bvh
from puppetcam.export.common import export_scale
from puppetcam.model.rotations import matrix_from_axis_angle, matrix_from_euler
from puppetcam.timeline import Timeline
from export_helpers import export_timeline, fk_world_positions

bvhio = pytest.importorskip("bvhio", reason="bvhio (the third-party BVH reader) is in the test extras")


def _read_positions(path, names):
    root = bvhio.readAsHierarchy(str(path))
    joints = {j.Name: j for j, _, _ in root.layout()}
    n_frames = len(root.Keyframes)
    out = np.empty((n_frames, len(names), 3))
    for f in range(n_frames):
        root.loadPose(f)
        for i, name in enumerate(names):
            p = joints[name].PositionWorld
            out[f, i] = (p.x, p.y, p.z)
    return out


@pytest.mark.parametrize("height_m", [None, 1.75])
def test_bvhio_reads_the_joint_positions_of_puppetcams_kinematics(tmp_path, puppet, rng, height_m):
    tl = export_timeline(puppet, rng)
    path = tmp_path / "anim.bvh"
    fps = 24
    n = write_bvh(path, tl, fps=fps, height_m=height_m)
    samples = tl.sample(fps)
    assert n == len(samples) == 49
    scale = export_scale(puppet, height_m)
    expected = fk_world_positions(puppet, samples, scale)
    got = _read_positions(path, puppet.joint_names)
    assert got.shape == expected.shape
    err = np.abs(got - expected).max()
    # the file keeps 6 decimals: micrometres of a 30 cm puppet, or of the 1.75 m character
    assert err < 2e-5 * scale, err
    text = path.read_text()
    assert f"Frame Time: {1 / fps:.8f}" in text and "End Site" in text
    if height_m:
        # the character stands height_m tall: head well above a metre
        assert expected[..., puppet.index("head"), 1].max() - expected[..., puppet.index("l_ankle"), 1].min() > 1.0


def test_euler_tracks_are_continuous_and_exact():
    # a joint spinning a full turn and a half about a tilted axis: no 360-degree jumps between frames
    axis = np.array([0.3, 1.0, 0.2]) / np.linalg.norm([0.3, 1.0, 0.2])
    R = np.array([matrix_from_axis_angle(axis, a) for a in np.linspace(0, 3 * np.pi, 200)])
    e = euler_tracks(R)
    assert np.abs(np.diff(e, axis=0)).max() < 0.2
    for f in range(0, 200, 17):
        assert np.allclose(matrix_from_euler("ZXY", e[f]), R[f], atol=1e-12)


def test_hierarchy_follows_the_puppet(puppet, rng):
    tl = export_timeline(puppet, rng)
    doc = bvh_document(puppet, tl.sample(10))
    assert doc.root.name == "pelvis" and len(doc.root.channels) == 6
    assert doc.motion.shape == (21, 6 + 3 * (len(puppet.joints) - 1))
    text = format_bvh(doc)
    assert text.count("JOINT ") == len(puppet.joints) - 1
    assert text.count("End Site") == sum(1 for i in range(len(puppet.joints)) if not puppet.children(i))


@pytest.mark.parametrize("names", ["mixamo", "mixamorig"])
def test_mixamo_names_keep_the_motion(tmp_path, puppet, rng, names):
    """The same motion under Mixamo's names: bvhio finds each renamed joint where puppetcam's joint is."""
    from puppetcam.export.names import MIXAMO, joint_names

    tl = export_timeline(puppet, rng)
    write_bvh(tmp_path / "plain.bvh", tl, fps=12)
    write_bvh(tmp_path / "named.bvh", tl, fps=12, names=names)
    file_names = joint_names(puppet, names)
    assert file_names[puppet.index("l_shoulder")].endswith("LeftArm") and len(set(file_names)) == len(file_names)
    assert set(MIXAMO) == set(puppet.joint_names)
    got = _read_positions(tmp_path / "named.bvh", file_names)
    want = _read_positions(tmp_path / "plain.bvh", puppet.joint_names)
    assert np.array_equal(got, want)
    text = (tmp_path / "named.bvh").read_text()
    assert text.splitlines()[1] == f"ROOT {file_names[0]}" and "pelvis" not in text


def test_names_the_puppet_lacks_are_refused_by_name(tmp_path, puppet, rng):
    from dataclasses import replace

    tl = export_timeline(puppet, rng)
    with pytest.raises(ValueError, match="names must be one of puppet, mixamo, mixamorig, got 'rigify'"):
        write_bvh(tmp_path / "x.bvh", tl, names="rigify")
    tail = replace(puppet.joints[-1], name="tail")
    other = replace(puppet, joints=puppet.joints[:-1] + (tail,))
    with pytest.raises(ValueError, match=r"joints the mixamo names do not cover: tail .*names='puppet'"):
        write_bvh(tmp_path / "x.bvh", Timeline(other, list(tl.keys)), names="mixamo")
    assert not (tmp_path / "x.bvh").exists()


def test_the_export_command_writes_the_names_asked_for(tmp_path, puppet, rng):
    from puppetcam.cli import main
    from puppetcam.project import Project, save_project

    project = tmp_path / "p.puppetcam"
    save_project(project, Project.for_puppet(puppet, timeline=export_timeline(puppet, rng)))
    out = tmp_path / "out.bvh"
    assert main(["export", str(project), "--bvh", str(out), "--bvh-names", "mixamorig", "--gltf",
                 str(tmp_path / "out.glb"), "--no-gltf-mesh", "--gltf-names", "mixamo"]) == 0
    assert out.read_text().splitlines()[1] == "ROOT mixamorig:Hips"
    from gltf_test_reader import read

    doc, _ = read(tmp_path / "out.glb")
    assert "meshes" not in doc and len(doc["skins"]) == 1
    assert [n["name"] for n in doc["nodes"][:3]] == ["Hips", "Spine", "Head"]
