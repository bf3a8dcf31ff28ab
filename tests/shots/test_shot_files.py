"""Shot sets kept with their keys in the project file (version 4) and keys solved again from them."""

import json

import cv2
import numpy as np
import pytest

import puppetcam
from puppetcam import FileFormatError
from puppetcam.model.kinematics import Skeleton, pose_from_angles
from puppetcam.pipeline.reshoot import MissingShotFrame, resolve_key
from puppetcam.project import Project, load_project, save_project
from puppetcam.shots import FrameSource, ShotSet, solve_shots
from puppetcam.synth.motion import key_poses
from puppetcam.synth.shots import orbit_shots, render_shots
from puppetcam.timeline import Timeline, keyframe_from_solve

PUPPET = puppetcam.default_puppet()


def _rendered_key(tmp_path, live_second=False):
    rng = np.random.default_rng(11)
    s = orbit_shots(PUPPET, rng, n_shots=2, spacing_deg=60.0, pose=pose_from_angles(PUPPET, key_poses(PUPPET, rng, 1)[0]))
    images, _ = render_shots(PUPPET, s, rng)
    shots = []
    for n, (shot, image) in enumerate(zip(s.shot_set, images)):
        if live_second and n == 1:
            ok, png = cv2.imencode(".png", image)
            shots.append(shot.replace(source=FrameSource(image=png.tobytes())))
        else:
            path = tmp_path / f"shot{n}.png"
            cv2.imwrite(str(path), image)
            shots.append(shot.replace(source=FrameSource(str(path), 0)))
    shot_set = ShotSet(tuple(shots))
    out = solve_shots(PUPPET, shot_set)
    key = keyframe_from_solve(1.0, out.result).replace(shots=shot_set)
    return key, s


def test_project_keeps_shot_sets_and_a_key_is_solved_again(tmp_path):
    key, truth = _rendered_key(tmp_path, live_second=True)
    project = Project.for_puppet(PUPPET, name="shots", timeline=Timeline(PUPPET, [key]))
    path = tmp_path / "p.puppetcam"
    save_project(path, project)
    doc = json.loads(path.read_text())
    assert doc["version"] == 4 and len(doc["timeline"]["keys"][0]["shots"]) == 2
    again = load_project(path)
    assert again.timeline.keys[0] == key and again.timeline.keys[0].shots == key.shots
    new, out = resolve_key(PUPPET, again.timeline.keys[0])
    assert out and new.shots is not None and len(new.shots) == 2
    skel = Skeleton(PUPPET)
    err = np.linalg.norm(skel.marker_positions(new.pose.R_local) - skel.marker_positions(truth.pose.R_local), axis=1)
    assert np.median(err) / PUPPET.height_m < 0.02
    assert new.time_s == key.time_s


def test_a_missing_source_file_is_named_and_nothing_is_lost(tmp_path):
    key, _ = _rendered_key(tmp_path)
    (tmp_path / "shot1.png").unlink()
    with pytest.raises(MissingShotFrame, match=r"shot 2: cannot read its frame from .*shot1.png: no such file"):
        resolve_key(PUPPET, key)
    assert key.shots[1].source.path.endswith("shot1.png")  # the key still holds its shots


def test_version_3_files_still_load(tmp_path):
    project = Project.for_puppet(PUPPET, name="old")
    path = tmp_path / "p.puppetcam"
    save_project(path, project)
    doc = json.loads(path.read_text())
    doc["version"] = 3
    path.write_text(json.dumps(doc))
    assert load_project(path).name == "old"


@pytest.mark.parametrize("change, field", [
    (lambda s: s[0].update(points_px=[[1.0, 2.0]]), "shots[0].points_px"),
    (lambda s: s[1].update(source={"image_base64": "***"}), "shots[1].source.image_base64"),
    (lambda s: s[1].update(source={"image_base64": "R0lGODlh"}), "shots[1].source"),
    (lambda s: s[0].update(source={"path": "", "frame": 0}), "shots[0].source.path"),
    (lambda s: s[0].update(source={"path": "a.avi", "frame": -2}), "shots[0].source.frame"),
    (lambda s: s[1].update(width=1280), "shots"),
    (lambda s: s[0].update(points_px=[None] * 15), "shots"),
    (lambda s: s.clear(), "shots"),
])
def test_malformed_shots_are_named(tmp_path, change, field):
    key, _ = _rendered_key(tmp_path, live_second=True)
    path = tmp_path / "p.puppetcam"
    save_project(path, Project.for_puppet(PUPPET, timeline=Timeline(PUPPET, [key])))
    doc = json.loads(path.read_text())
    change(doc["timeline"]["keys"][0]["shots"])
    path.write_text(json.dumps(doc))
    with pytest.raises(FileFormatError, match=r"timeline\.keys\[0\]\." + field.replace("[", r"\[").replace("]", r"\]")):
        load_project(path)
