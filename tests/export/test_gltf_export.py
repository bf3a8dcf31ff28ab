"""glTF export: our own reader gives puppetcam's joint positions, and the Khronos glTF-Validator finds no errors."""

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from puppetcam.export.common import export_scale
from puppetcam.export.gltf import write_gltf
from export_helpers import export_timeline, fk_world_positions
from gltf_test_reader import accessor, node_world_positions, read

TOOLS = Path(__file__).resolve().parents[2] / "tools" / "gltf-validator"
NODE = shutil.which("node")
MODES = {"mixed": ("smooth", "linear", "stepped", "smooth", "smooth"), "stepped": ("stepped",) * 5,
         "linear": ("linear",) * 5, "single_key": ("smooth",)}
FILES = {"embedded.gltf": {}, "separate.gltf": {"embed": False}, "binary.glb": {}}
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
    assert [n["name"] for n in doc["nodes"]] == list(puppet.joint_names)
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
    got = node_world_positions(doc, buffer, samples.times)
    tol = 2e-6 * scale * 10
    if mode == "mixed":
        # sampled at 24 fps, read at 30: what is left is the error of going linearly from sample to sample on the
        # smooth segments (measured 0.55 mm on this 30 cm puppet); steps stay steps (a sample just before each)
        tol = 0.002 * scale
        at_samples = node_world_positions(doc, buffer, t_in)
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
    # what is left are infos: leaf joints are nodes without a mesh (NODE_EMPTY)
    assert {m["code"] for m in report["messages"]} <= {"NODE_EMPTY"}


def test_bad_gltf_suffix(tmp_path, puppet, rng):
    with pytest.raises(ValueError, match=r"\.gltf or \.glb"):
        write_gltf(tmp_path / "x.fbx", export_timeline(puppet, rng))
