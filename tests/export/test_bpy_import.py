"""The skinned glTF and the BVH with Mixamo names import into a current Blender (5, the ``bpy`` module from pip):
an armature with the puppet's bones whose heads follow puppetcam's forward kinematics, and a body that moves with
them.

One process imports every file (``bpy_import.py``, run with the Python that has bpy: :mod:`bpy_python`). Skipped,
with the reason, where none has it (.ci/run installs the ``blender`` extra into ``.venv-blender``). Frames are compared where the file
holds a sample (Blender interpolates quaternion components between keys, glTF slerps).
"""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from puppetcam.export.bvh import write_bvh
from puppetcam.export.common import export_scale
from puppetcam.export.gltf import write_gltf
from puppetcam.export.gltf_mesh import bind_positions, puppet_mesh
from puppetcam.export.names import joint_names
from bpy_python import HINT, bpy_python
from export_helpers import export_timeline

SCRIPT = Path(__file__).with_name("bpy_import.py")
FPS = 24  # Blender's default scene rate: glTF times map to frames t * 24
GLTF = {"sampled.glb": (("smooth", "linear", "stepped", "smooth", "smooth"), 1.75, True, "puppet"),
        "linear_mixamorig.gltf": (("linear",) * 5, None, True, "mixamorig"),
        "stepped_no_mesh.gltf": (("stepped",) * 5, 0.5, False, "puppet")}
BVH = {"mixamo.bvh": ("mixamo", 1.75), "mixamorig.bvh": ("mixamorig", None)}
MESH_FRAMES = [0, 12, 31, 43]


def _frames_at_samples(timeline, modes):
    """Frames (at FPS) that are samples of the glTF: all for keys with STEP, the key frames for LINEAR, the
    frames for sampled files."""
    frames = np.arange(int(round(timeline.duration_s * FPS)) + 1)
    if set(modes) == {"linear"}:
        frames = frames[np.isin(frames, np.round(timeline.times * FPS))]
    return [int(f) for f in frames]


@pytest.fixture(scope="module")
def bpy_report(tmp_path_factory, puppet):
    python = bpy_python()
    if python is None:
        pytest.skip(f"no Python with the bpy module (Blender 5) for the Blender import checks: {HINT}")
    folder = tmp_path_factory.mktemp("bpy")
    rng = np.random.default_rng(23)
    entries, cases = [], {}
    for name, (modes, height, mesh, names) in GLTF.items():
        tl = export_timeline(puppet, rng, modes)
        path = folder / name
        write_gltf(path, tl, fps=FPS, height_m=height, mesh=mesh, names=names)
        frames = _frames_at_samples(tl, modes)
        entries.append({"path": str(path), "kind": "gltf", "frames": frames,
                        "mesh_frames": [f for f in MESH_FRAMES if f in frames] if mesh else []})
        cases[name] = (tl, height)
    for name, (names, height) in BVH.items():
        tl = export_timeline(puppet, rng)
        path = folder / name
        write_bvh(path, tl, fps=FPS, height_m=height, names=names)
        entries.append({"path": str(path), "kind": "bvh", "frames": list(range(1, 50, 4))})  # frame 1 is 0 s
        cases[name] = (tl, height)
    spec, out = folder / "spec.json", folder / "report.json"
    spec.write_text(json.dumps({"files": entries}))
    run = subprocess.run([python, str(SCRIPT), str(spec), str(out)], capture_output=True, text=True,
                         timeout=600)
    assert out.is_file(), f"bpy wrote no report (exit {run.returncode}):\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}"
    report = json.loads(out.read_text())
    return {Path(k).name: v for k, v in report["files"].items()}, cases


def _heads(got, names):
    return np.array([[frame[n] for n in names] for frame in got["frames"].values()])


def _world(puppet, timeline, frames, scale, first=0):
    return timeline.evaluate((np.array(frames, float) - first) / FPS).joint_world(puppet, scale=scale)


@pytest.mark.parametrize("name", list(GLTF))
def test_the_skinned_gltf_imports_as_an_armature_following_puppetcams_kinematics(bpy_report, puppet, name):
    report, cases = bpy_report
    got, (tl, height) = report[name], cases[name]
    mesh, names = GLTF[name][2:]
    bones = joint_names(puppet, names)
    assert got["armatures"] == 1, got["objects"]
    assert got["bones"] == list(bones)
    assert len(got["skinned_meshes"]) == (1 if mesh else 0)
    assert got["fps"] == FPS
    frames = [int(f) for f in got["frames"]]
    assert len(frames) >= 5
    scale = export_scale(puppet, height)
    _, want = _world(puppet, tl, frames, scale)
    err = np.abs(_heads(got, bones) - want).max()
    assert err < 1e-4 * scale, err


@pytest.mark.parametrize("name", [n for n, (_, _, mesh, _) in GLTF.items() if mesh])
def test_the_body_moves_with_its_bones_in_blender(bpy_report, puppet, name):
    """Every vertex is bound to one joint: in Blender it sits where that joint's motion carries its bind
    position (which checks the inverse bind matrices, not only the joints)."""
    report, cases = bpy_report
    got, (tl, height) = report[name], cases[name]
    scale = export_scale(puppet, height)
    body = puppet_mesh(puppet, scale=scale)
    bind = bind_positions(puppet, scale=scale)
    frames = [int(f) for f in got["mesh_frames"]]
    assert len(frames) >= 2
    R, p = _world(puppet, tl, frames, scale)
    for k, f in enumerate(frames):
        j = body.joints
        want = np.einsum("vij,vj->vi", R[k, j], body.positions - bind[j]) + p[k, j]
        have = np.array(got["mesh_frames"][str(f)])
        assert have.shape == want.shape
        # Blender may order the vertices its own way: the nearest expected vertex of each, both ways
        d = np.linalg.norm(have[:, None] - want[None], axis=2)
        assert max(d.min(axis=1).max(), d.min(axis=0).max()) < 1e-4 * scale, (f, d.min(axis=1).max())


@pytest.mark.parametrize("name", list(BVH))
def test_the_bvh_with_mixamo_names_imports_with_those_bone_names(bpy_report, puppet, name):
    report, cases = bpy_report
    got, (tl, height) = report[name], cases[name]
    names = joint_names(puppet, BVH[name][0])
    assert got["armatures"] == 1
    assert set(got["bones"]) == set(names) and "Hips" in names[0]
    scale = export_scale(puppet, height)
    frames = [int(f) for f in got["frames"]]
    assert got["fps"] == pytest.approx(FPS, rel=1e-5)
    _, want = _world(puppet, tl, frames, scale, first=1)
    err = np.abs(_heads(got, names) - want).max()
    assert err < 2e-5 * scale + 1e-5, err  # the file's 6 decimals, Blender's float32
