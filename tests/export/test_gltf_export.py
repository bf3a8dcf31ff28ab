"""glTF export: our own reader gives puppetcam's joint positions, and the Khronos glTF-Validator finds no errors."""

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from puppetcam.export.common import export_scale
from puppetcam.export.gltf import write_gltf
from puppetcam.export.names import joint_names
from export_helpers import export_timeline, fk_world_positions
from gltf_test_reader import accessor, node_world_matrices, node_world_positions, read

TOOLS = Path(__file__).resolve().parents[2] / "tools" / "gltf-validator"
NODE = shutil.which("node")
MODES = {"mixed": ("smooth", "linear", "stepped", "smooth", "smooth"), "stepped": ("stepped",) * 5,
         "linear": ("linear",) * 5, "single_key": ("smooth",)}
FILES = {"embedded.gltf": {}, "separate.gltf": {"embed": False}, "binary.glb": {}, "no_mesh.gltf": {"mesh": False},
         "mixamorig.gltf": {"names": "mixamorig"}}
EXPECT_INTERPOLATION = {"mixed": "LINEAR", "stepped": "STEP", "linear": "LINEAR", "single_key": "STEP"}


@pytest.fixture(scope="module")
def exported(tmp_path_factory, puppet):
    folder = tmp_path_factory.mktemp("gltf")
    rng = np.random.default_rng(11)
    out = {}
    for mode, modes in MODES.items():
        tl = export_timeline(puppet, rng, modes)
        for name, options in FILES.items():
            path = folder / f"{mode}_{name}"
            written = write_gltf(path, tl, fps=24, height_m=1.75 if "glb" in name else None, **options)
            assert written[0] == path and len(written) == (2 if options.get("embed") is False else 1)
            out[(mode, name)] = (path, tl, 1.75 if "glb" in name else None)
    return out


@pytest.mark.parametrize("mode", list(MODES))
@pytest.mark.parametrize("name", list(FILES))
def test_node_world_transforms_match_forward_kinematics(exported, puppet, mode, name):
    path, tl, height = exported[(mode, name)]
    doc, buffer = read(path)
    N = len(puppet.joints)
    assert [n["name"] for n in doc["nodes"][:N]] == list(joint_names(puppet, FILES[name].get("names", "puppet")))
    assert len(doc["nodes"]) == (N if name == "no_mesh.gltf" else N + 1)  # the body's node
    samplers = doc["animations"][0]["samplers"]
    assert {s["interpolation"] for s in samplers} == {EXPECT_INTERPOLATION[mode]}
    channels = doc["animations"][0]["channels"]
    assert sum(c["target"]["path"] == "rotation" for c in channels) == len(puppet.joints)
    assert [c["target"]["node"] for c in channels if c["target"]["path"] == "translation"] == [0]
    t_in = accessor(doc, buffer, samplers[0]["input"])
    acc = doc["accessors"][samplers[0]["input"]]
    assert acc["min"] == [t_in.min()] and acc["max"] == [t_in.max()]
    if mode != "mixed":
        assert np.allclose(t_in, tl.times)  # the keys themselves
    else:
        assert len(t_in) == len(tl.sample(24)) + 1  # the frames and the stepped segment's last moment
        assert np.isin(np.float32(tl.times), t_in).all()
    for view in doc["bufferViews"]:
        assert view["byteOffset"] % 4 == 0
    # compare at 30 fps, between the keys and the samples too
    samples = tl.sample(30)
    scale = export_scale(puppet, height)
    want = fk_world_positions(puppet, samples, scale)
    got = node_world_positions(doc, buffer, samples.times)[:, :N]  # the joints (not the body's node)
    tol = 2e-6 * scale * 10
    if mode == "mixed":
        # sampled at 24 fps, read at 30: what is left is the error of going linearly from sample to sample on the
        # smooth segments (measured 0.55 mm on this 30 cm puppet); steps stay steps (a sample just before each)
        tol = 0.002 * scale
        at_samples = node_world_positions(doc, buffer, t_in)[:, :N]
        exact = fk_world_positions(puppet, tl.evaluate(t_in), scale)
        assert np.abs(at_samples - exact).max() < 2e-6 * scale * 10
    assert np.abs(got - want).max() < tol, np.abs(got - want).max()


@pytest.fixture(scope="module")
def validator_reports(exported):
    script = TOOLS / "validate.js"
    if NODE is None:
        pytest.skip("node is not installed: the Khronos glTF-Validator cannot run")
    if not (TOOLS / "node_modules" / "gltf-validator").is_dir():
        pytest.skip(f"the glTF-Validator is not installed: run 'npm install' in {TOOLS}")
    files = [str(p) for p, _, _ in exported.values()]
    run = subprocess.run([NODE, str(script), *files], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    return {Path(r["file"]).name: r for r in json.loads(run.stdout)}


@pytest.mark.parametrize("mode", list(MODES))
@pytest.mark.parametrize("name", list(FILES))
def test_khronos_validator_finds_no_errors_or_warnings(validator_reports, mode, name):
    report = validator_reports[f"{mode}_{name}"]
    problems = [m for m in report["messages"] if m["severity"] <= 1]
    assert report["errors"] == 0 and report["warnings"] == 0, problems
    assert report["info"]["animationCount"] == 1
    assert report["info"]["hasSkins"] is True
    # no infos either, but without the body the skin is used by no mesh (UNUSED_OBJECT)
    assert [m["code"] for m in report["messages"]] == (["UNUSED_OBJECT"] if name == "no_mesh.gltf" else [])


def test_bad_gltf_suffix(tmp_path, puppet, rng):
    with pytest.raises(ValueError, match=r"\.gltf or \.glb"):
        write_gltf(tmp_path / "x.fbx", export_timeline(puppet, rng))


@pytest.mark.parametrize("name", ["binary.glb", "no_mesh.gltf"])
def test_the_skin_binds_the_joint_nodes_at_rest(exported, puppet, name):
    """The skin's joints are the joint nodes; each inverse bind matrix undoes its joint's world transform in the
    nodes' own (bind) pose; the body is bound one joint per vertex and sits at the scene's root untransformed."""
    path, tl, height = exported[("mixed", name)]
    doc, buffer = read(path)
    N = len(puppet.joints)
    (skin,) = doc["skins"]
    assert skin["joints"] == list(range(N)) and skin["skeleton"] == 0
    ibm = accessor(doc, buffer, skin["inverseBindMatrices"])
    world = node_world_matrices(doc)[:N]
    assert np.abs(ibm @ world - np.eye(4)).max() < 1e-6 * export_scale(puppet, height) * 10
    assert np.abs(world[:, :3, :3] - np.eye(3)).max() == 0  # the rest pose: joint frames parallel to the world
    if name == "no_mesh.gltf":
        assert "meshes" not in doc
        return
    body = doc["nodes"][N]
    assert doc["scenes"][0]["nodes"] == [0, N] and body["skin"] == 0 and body["mesh"] == 0
    assert not {"translation", "rotation", "scale", "matrix", "children"} & set(body)
    (prim,) = doc["meshes"][0]["primitives"]
    joints = accessor(doc, buffer, prim["attributes"]["JOINTS_0"])
    weights = accessor(doc, buffer, prim["attributes"]["WEIGHTS_0"])
    normals = accessor(doc, buffer, prim["attributes"]["NORMAL"])
    positions = accessor(doc, buffer, prim["attributes"]["POSITION"])
    assert np.all(weights == [1, 0, 0, 0]) and np.all(joints[:, 1:] == 0)
    assert np.abs(np.linalg.norm(normals, axis=1) - 1).max() < 1e-6
    # every joint with a bone or a leaf stub has vertices; the root's are its segments to its children
    assert set(joints[:, 0]) == set(range(N))
    # the body is where the bind pose puts it: the lowest joint (the ankles) on the floor, the boxes below them
    # reaching no lower than a third of the shin
    scale = export_scale(puppet, height)
    assert -0.1 * puppet.height_m * scale < positions[:, 1].min() < 0
    assert np.isclose(world[:, 1, 3].min(), 0.0, atol=1e-7)
