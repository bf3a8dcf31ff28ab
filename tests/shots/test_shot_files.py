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


def test_shot_paths_resolve_against_the_project_folder_like_its_recordings(tmp_path, monkeypatch):
    from puppetcam.pipeline.reshoot import read_frame
    from puppetcam.project.document import resolve_path

    (tmp_path / "proj" / "shots").mkdir(parents=True)
    image = np.full((48, 64, 3), 7, np.uint8)
    cv2.imwrite(str(tmp_path / "proj" / "shots" / "a.png"), image)
    elsewhere = tmp_path / "elsewhere"
    (elsewhere / "shots").mkdir(parents=True)
    cv2.imwrite(str(elsewhere / "shots" / "a.png"), image + 100)
    monkeypatch.chdir(elsewhere)  # the same relative path from the current directory is another file
    assert resolve_path("shots/a.png", tmp_path / "proj") == tmp_path / "proj" / "shots" / "a.png"
    assert resolve_path(tmp_path / "x.png", tmp_path / "proj") == tmp_path / "x.png"
    assert np.array_equal(read_frame(FrameSource("shots/a.png"), base=tmp_path / "proj"), image)
    # a live camera's index is never joined to the folder: it is named as what it is
    with pytest.raises(MissingShotFrame, match="a live camera's frame cannot be read again"):
        read_frame(FrameSource("0", 3), base=tmp_path / "proj")


def test_keys_solved_again_from_their_frames_go_in_and_out_undoably(tmp_path):
    """After new colours: every key with a shot set is detected afresh from its frames and solved again
    (resolve_keys_from_frames), a key without shots is kept, a key whose frame is gone is reported by file and
    kept; ReplaceKeys puts the new keys in as one edit and its undo restores the timeline exactly."""
    from puppetcam.pipeline.reshoot import resolve_keys_from_frames
    from puppetcam.project.document import WorldFrame
    from puppetcam.timeline import ReplaceKeys, UndoStack

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    good, truth = _rendered_key(tmp_path / "a")
    # its points as a wrong colour profile left them: the two wrists' colours taken for each other, the fit bent
    names = list(PUPPET.marker_names)
    swap = np.arange(len(names))
    a, b = names.index("l_wrist"), names.index("r_wrist")
    swap[[a, b]] = swap[[b, a]]
    bent = ShotSet(tuple(s.replace(points_px=s.points_px[swap]) for s in good.shots))
    stale = keyframe_from_solve(1.0, solve_shots(PUPPET, bent).result).replace(shots=good.shots)
    gone, _ = _rendered_key(tmp_path / "b")
    gone = gone.replace(time_s=2.0)
    (tmp_path / "b" / "shot0.png").unlink()
    plain = keyframe_from_solve(0.0, solve_shots(PUPPET, bent).result)  # a key of one live frame: no shots
    timeline = Timeline(PUPPET, [plain, stale, gone])
    before = timeline.keys

    out = resolve_keys_from_frames(PUPPET, timeline.keys, WorldFrame())
    assert sorted(out.resolved) == [1.0] and out.kept == (0.0,)
    assert [t for t, _ in out.failed] == [2.0] and "shot0.png" in out.failed[0][1]
    assert "1 key(s) re-solved" in out.summary()
    skel = Skeleton(PUPPET)

    def err(key):
        return np.median(np.linalg.norm(skel.marker_positions(key.pose.R_local)
                                        - skel.marker_positions(truth.pose.R_local), axis=1)) / PUPPET.height_m

    assert err(out.resolved[1.0]) < 0.01 and err(stale) > 2 * err(out.resolved[1.0])

    stack = UndoStack(timeline)
    stack.push(ReplaceKeys(out.resolved))
    assert timeline.keys[1] == out.resolved[1.0] and timeline.keys[0] == plain and timeline.keys[2] == gone
    stack.undo()
    assert timeline.keys == before
    with pytest.raises(ValueError, match="no key at 5.000 s"):
        ReplaceKeys({5.0: out.resolved[1.0].replace(time_s=5.0)}).do(timeline)
    assert timeline.keys == before
