"""Running the Blender add-on in a subprocess with ``bpy`` (Blender as a Python module: the optional extra
``blender``, which .ci/run installs into .venv-blender, because bpy needs numpy < 2 and puppetcam's OpenCV numpy 2).
Each Blender run is ``BPY_PYTHON bl_driver.py CONFIG`` and reports as JSON; the driver needs only bpy and the
add-on, never puppetcam."""

import json
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from puppetcam.model.kinematics import pose_from_angles
from puppetcam.stream.addon import build_addon_zip, bpy_python

BPY_PYTHON = bpy_python()
needs_bpy = pytest.mark.skipif(BPY_PYTHON is None, reason="bpy (Blender as a Python module) is not installed: "
                                                          "python3 -m venv .venv-blender && .venv-blender/bin/pip "
                                                          "install -e '.[blender]' (.ci/run does)")
DRIVER = Path(__file__).with_name("bl_driver.py")
C = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # puppetcam world (y up) -> Blender (z up)


def extracted_addon(folder):
    """The add-on zip as `puppetcam blender-addon` makes it, extracted to folder/puppetcam_live; returns folder."""
    z = build_addon_zip(folder / "puppetcam_live.zip")
    with zipfile.ZipFile(z) as f:
        f.extractall(folder / "puppetcam_live")
    return folder


def start_blender(folder, port, **config):
    """Start the driver (returns the Popen and the path its report will be written to)."""
    out = folder / f"report_{port}.json"
    cfg = {"addon_path": str(extracted_addon(folder)), "port": port, "out": str(out), **config}
    path = folder / f"config_{port}.json"
    path.write_text(json.dumps(cfg))
    proc = subprocess.Popen([BPY_PYTHON, str(DRIVER), str(path)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    return proc, out


def finish(proc, out, timeout_s=90):
    text, _ = proc.communicate(timeout=timeout_s)
    assert out.is_file(), f"the Blender driver wrote no report (exit {proc.returncode}):\n{text[-4000:]}"
    return json.loads(out.read_text())


def random_poses(puppet, n, rng, *, spread=0.8):
    """n random poses within the limits (clipped), random root turns and places: (R_local, R_root, t_root)."""
    from scipy.spatial.transform import Rotation
    lo = np.concatenate([j.limits[:, 0] for j in puppet.joints if j.n_dof])
    hi = np.concatenate([j.limits[:, 1] for j in puppet.joints if j.n_dof])
    out = []
    for _ in range(n):
        angles = np.clip(rng.uniform(-spread, spread, puppet.n_internal) * np.pi, lo, hi)
        pose = pose_from_angles(puppet, angles)
        R = Rotation.from_rotvec(rng.normal(0, 0.5, 3)).as_matrix()
        t = rng.normal(0, 0.2, 3) + [0, 0, -0.6]
        out.append((pose.R_local, R, t))
    return out


def fk_blender(skeleton, R_local, R, t, scale):
    """Joint positions in Blender's axes, times scale: (N, 3)."""
    origin = skeleton.forward(R_local)[1]
    return (origin @ R.T + t) @ C.T * scale
