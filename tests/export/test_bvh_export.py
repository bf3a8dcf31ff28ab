import numpy as np
import pytest

from puppetcam.export.bvh import bvh_document, euler_tracks, format_bvh, write_bvh
from puppetcam.export.common import export_scale
from puppetcam.model.rotations import matrix_from_axis_angle, matrix_from_euler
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
