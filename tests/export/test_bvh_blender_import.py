"""The BVH file imports into Blender (headless) with joint world positions matching puppetcam's kinematics.

One Blender run reads several files. Skipped, with the reason, where Blender is not installed
(``apt-get install -y blender`` gives Debian's Blender 3.4; .ci/run installs it).
"""

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from puppetcam.export.bvh import write_bvh
from puppetcam.export.common import export_scale
from export_helpers import export_timeline, fk_world_positions

BLENDER = shutil.which("blender")
SCRIPT = Path(__file__).with_name("blender_read_bvh.py")
CASES = {"puppet_24fps": (24, None, ("smooth", "linear", "stepped", "smooth", "smooth")),
         "human_30fps": (30, 1.75, ("linear",) * 5),
         "stepped_12fps": (12, 0.5, ("stepped",) * 5)}


@pytest.fixture(scope="module")
def blender_report(tmp_path_factory, puppet):
    if BLENDER is None:
        pytest.skip("Blender is not installed (apt-get install -y blender): the BVH import check cannot run")
    folder = tmp_path_factory.mktemp("bvh_blender")
    rng = np.random.default_rng(5)
    expected, files = {}, []
    for name, (fps, height, modes) in CASES.items():
        tl = export_timeline(puppet, rng, modes)
        path = folder / f"{name}.bvh"
        write_bvh(path, tl, fps=fps, height_m=height)
        expected[name] = fk_world_positions(puppet, tl.sample(fps), export_scale(puppet, height))
        files.append(str(path))
    out = folder / "blender.json"
    run = subprocess.run([BLENDER, "-b", "--factory-startup", "--python", str(SCRIPT), "--", str(out), *files],
                         capture_output=True, text=True, timeout=120)
    assert out.is_file(), f"Blender wrote no report (exit {run.returncode}):\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}"
    report = json.loads(out.read_text())
    return {Path(k).stem: v for k, v in report["files"].items()}, expected


@pytest.mark.parametrize("name", list(CASES))
def test_blender_imports_the_bvh_with_puppetcams_joint_positions(blender_report, puppet, name):
    report, expected = blender_report
    got_doc = report[name]
    fps, height, _ = CASES[name]
    got = np.array([[frame[j] for j in puppet.joint_names] for frame in got_doc["frames"]])
    want = expected[name]
    assert got.shape == want.shape  # every frame, every joint, a bone of the same name
    assert got_doc["fps"] == pytest.approx(fps, rel=1e-5)
    assert got_doc["rotation_modes"] == ["ZXY"]
    scale = export_scale(puppet, height)
    err = np.abs(got - want).max()
    # Blender keeps float32; the file 6 decimals
    assert err < 2e-5 * scale + 1e-5, err
