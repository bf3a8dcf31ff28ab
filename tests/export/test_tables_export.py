import csv
import json

import numpy as np
import pytest

from puppetcam.export.tables import dof_names, write_csv, write_json
from puppetcam.model.kinematics import pose_from_angles
from export_helpers import export_timeline, fk_world_positions


def test_json_and_csv_hold_angles_and_world_positions(tmp_path, puppet, rng):
    tl = export_timeline(puppet, rng)
    fps, height = 20, 1.75
    assert write_json(tmp_path / "f.json", tl, fps=fps, height_m=height) == 41
    assert write_csv(tmp_path / "f.csv", tl, fps=fps, height_m=height) == 41
    samples = tl.sample(fps)
    scale = height / puppet.height_m
    want = fk_world_positions(puppet, samples, scale)
    doc = json.loads((tmp_path / "f.json").read_text())
    assert doc["format"] == "puppetcam.frames" and doc["version"] == 1 and doc["dofs"] == dof_names(puppet)
    assert len(doc["frames"]) == 41 and doc["scale"] == pytest.approx(scale)
    for f in (0, 13, 40):
        frame = doc["frames"][f]
        got = np.array([frame["positions_m"][n] for n in puppet.joint_names])
        assert np.allclose(got, want[f], atol=1e-12)
        # the angles rebuild the pose
        pose = pose_from_angles(puppet, np.radians(frame["angles_deg"]))
        assert np.allclose(pose.R_local, samples.R_local[f], atol=1e-9)
    with open(tmp_path / "f.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    assert header[:2] == ["frame", "time_s"] and "l_shoulder.z_deg" in header and "l_elbow_deg" in header
    assert "r_ankle.y_m" in header and len(body) == 41
    col = header.index("head.y_m")
    assert float(body[13][col]) == want[13, puppet.index("head"), 1]
    a = header.index("l_elbow_deg")
    assert float(body[13][a]) == pytest.approx(doc["frames"][13]["angles_deg"][dof_names(puppet).index("l_elbow")])
