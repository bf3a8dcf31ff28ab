"""DeepMimic clips: reading, the humanoid's forward kinematics, resampling and retargeting onto the puppet."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from puppetcam import FileFormatError
from puppetcam.cli import main
from puppetcam.model.kinematics import Skeleton, angles_from_pose
from puppetcam.synth.deepmimic import (
    DEEPMIMIC_LIMBS, JOINTS, POINTS, bundled_deepmimic_clips, deepmimic_clips, deepmimic_dir,
    deepmimic_targets, find_deepmimic_clip, load_deepmimic, retarget_deepmimic)
from puppetcam.synth.retarget import raw_limb_poses

SHARED = Path(__file__).resolve().parents[3] / "shared" / "motion" / "deepmimic"
ALL_CLIPS = ("backflip", "cartwheel", "crawl", "getup_facedown", "getup_faceup", "jump", "kick", "punch", "roll",
             "run", "spin", "spinkick", "walk")
needs_shared = pytest.mark.skipif(
    not SHARED.is_dir(), reason=f"the thirteen DeepMimic clips are not on this machine (looked in {SHARED})")
BUNDLED = {p.stem: p for p in bundled_deepmimic_clips()}


def _row(duration=1.0 / 30, pos=(0.0, 0.85, 0.0), **joints):
    """One frame: every joint at rest unless given (a quaternion w, x, y, z or a hinge angle)."""
    row = [duration, *pos]
    for name in JOINTS:
        default = 0.0 if name.endswith(("knee", "elbow")) else [1.0, 0.0, 0.0, 0.0]
        value = joints.get(name, default)
        row.extend([value] if np.isscalar(value) else list(value))
    return row


def _quat(axis, deg):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    h = math.radians(deg) / 2
    return [math.cos(h), *(math.sin(h) * a)]


def _write(tmp_path, frames, name="clip.txt", loop="none"):
    path = tmp_path / name
    path.write_text(json.dumps({"Loop": loop, "Frames": frames}))
    return path


def _limits(puppet):
    lo = np.concatenate([j.limits[:, 0] for j in puppet.joints if j.n_dof])
    hi = np.concatenate([j.limits[:, 1] for j in puppet.joints if j.n_dof])
    return lo, hi


def _dof(puppet, joint, k=0):
    i = puppet.index(joint)
    return sum(j.n_dof for j in puppet.joints[:i]) + k


def test_three_clips_are_bundled_and_small():
    assert sorted(BUNDLED) == ["kick", "punch", "walk"]
    assert sum(p.stat().st_size for p in BUNDLED.values()) < 200_000
    assert (BUNDLED["walk"].parent / "README.md").read_text().count("zlib") >= 1


@needs_shared
def test_bundled_clips_are_copies_of_the_shared_ones():
    for name, path in BUNDLED.items():
        assert path.read_bytes() == (SHARED / f"{name}.txt").read_bytes()


def test_walk_forward_kinematics_stands_upright():
    clip = load_deepmimic(BUNDLED["walk"])
    assert clip.frames == 39 and clip.loop == "wrap"
    assert clip.duration_s == pytest.approx(38 * 0.033332)
    P = clip.world()
    at = {n: P[:, k] for k, n in enumerate(POINTS)}
    y = {n: v[:, 1] for n, v in at.items()}
    assert np.all(y["head"] > y["neck"]) and np.all(y["neck"] > y["chest"]) and np.all(y["chest"] > y["root"])
    for side in ("left", "right"):
        assert np.all(y[f"{side}_knee"] < y[f"{side}_hip"] - 0.3) and np.all(y[f"{side}_ankle"] < y[f"{side}_knee"])
        assert np.all(y[f"{side}_wrist"] < y[f"{side}_shoulder"])
    # the feet reach the floor (ankle joint about 5 cm above the sole) and the head is at a person's height
    assert y["left_ankle"].min() == pytest.approx(0.053, abs=0.02) and y["right_ankle"].min() < 0.08
    assert 1.4 < y["head"].mean() < 1.6
    # convention: x forward (the walk heads +x), z to the figure's right
    assert at["root"][-1, 0] - at["root"][0, 0] > 1.0
    assert np.all(at["right_hip"][:, 2] > at["left_hip"][:, 2])
    assert np.all(at["right_shoulder"][:, 2] > at["left_shoulder"][:, 2])
    # knees bend backwards (negative angles), the knee then ahead of the hip-ankle line; elbows bend forwards
    for side in ("left", "right"):
        knee = clip.hinge_angle[:, JOINTS.index(f"{side}_knee")]
        assert knee.max() < 0 and knee.min() < math.radians(-60)
        bent = knee < math.radians(-30)
        mid = 0.5 * (at[f"{side}_hip"] + at[f"{side}_ankle"])
        assert np.all(at[f"{side}_knee"][bent, 0] > mid[bent, 0] + 0.03)
        assert clip.hinge_angle[:, JOINTS.index(f"{side}_elbow")].min() > 0


@pytest.mark.parametrize("change, where", [
    (lambda d: "not json {", ""),
    (lambda d: json.dumps({"Loop": "none"}), "Frames"),
    (lambda d: json.dumps({"Loop": "none", "Frames": d[:2] + [d[2][:-1]]}), "Frames\\[2\\]"),
    (lambda d: json.dumps({"Loop": "none", "Frames": d[:2] + [d[2][:5] + ["x"] + d[2][6:]]}), "Frames\\[2\\]"),
    (lambda d: json.dumps({"Loop": "none", "Frames": d[:1] + [d[1][:7] + [float("nan")] + d[1][8:]]}),
     "Frames\\[1\\]"),
    (lambda d: json.dumps({"Loop": "none", "Frames": d[:2] + [_row(right_hip=[0.0, 0.0, 0.0, 0.0])]}),
     "Frames\\[2\\] right_hip quaternion"),
    (lambda d: json.dumps({"Loop": "none", "Frames": d[:1] + [_row(left_shoulder=[2.0, 0.0, 0.0, 0.0])]}),
     "Frames\\[1\\] left_shoulder quaternion"),
    (lambda d: json.dumps({"Loop": "none", "Frames": [_row(duration=-0.1)] + d[1:]}), "Frames\\[0\\] duration"),
    (lambda d: json.dumps({"Loop": "none", "Frames": [_row(duration=0.0)] + d[1:]}), "Frames\\[0\\] duration"),
    (lambda d: json.dumps({"Loop": 3, "Frames": d}), "Loop"),
])
def test_malformed_clip_names_file_and_field(tmp_path, change, where):
    good = [_row() for _ in range(3)]
    path = tmp_path / "bad.txt"
    path.write_text(change(good))
    with pytest.raises(FileFormatError, match=f"bad.txt: {where}"):
        load_deepmimic(path)


def test_missing_clip_is_a_file_format_error(tmp_path):
    with pytest.raises(FileFormatError, match="no such DeepMimic clip"):
        load_deepmimic(tmp_path / "nope.txt")


def test_slightly_off_unit_quaternions_are_normalised(tmp_path):
    q = 0.7 * np.array(_quat([0, 0, 1], 40.0))  # the bundled kick holds norms as low as 0.58
    clip = load_deepmimic(_write(tmp_path, [_row(right_shoulder=list(q)), _row()]))
    R = clip.rotation("right_shoulder")[0]
    assert np.allclose(R @ R.T, np.eye(3)) and math.degrees(math.acos((np.trace(R) - 1) / 2)) == pytest.approx(40.0)


def test_resampling_slerps_rotations_and_lerps_the_rest(tmp_path):
    frames = [_row(1.0, pos=(0, 0.8, 0), right_knee=-0.4, left_hip=_quat([0, 0, 1], 0)),
              _row(1.0, pos=(1, 0.9, 0), right_knee=-0.8, left_hip=_quat([0, 0, 1], 90)),
              _row(0.0, pos=(2, 0.8, 0), right_knee=-0.2, left_hip=_quat([1, 0, 0], 30))]
    clip = load_deepmimic(_write(tmp_path, frames))
    assert list(clip.times_s) == [0.0, 1.0, 2.0]
    same = clip.resampled(clip.times_s)
    assert np.allclose(same.R_local, clip.R_local) and np.allclose(same.hinge_angle, clip.hinge_angle)
    half = clip.resampled(np.array([0.5, 1.25]))
    np.testing.assert_allclose(half.root_position_m, [[0.5, 0.85, 0.0], [1.25, 0.875, 0.0]])
    assert half.hinge_angle[0, JOINTS.index("right_knee")] == pytest.approx(-0.6)
    R = half.rotation("left_hip")[0]
    assert math.degrees(math.acos((np.trace(R) - 1) / 2)) == pytest.approx(45.0)  # half of 90, not a blend
    assert np.allclose(R @ np.array([0, 0, 1.0]), [0, 0, 1])  # about the same axis


def _single_pose_motion(puppet, tmp_path, **joints):
    clip = load_deepmimic(_write(tmp_path, [_row(**joints), _row(**joints)]))
    motion = retarget_deepmimic(puppet, clip, fps=30.0)
    return motion, np.degrees(angles_from_pose(puppet, motion.poses[0]))


def test_rest_pose_maps_onto_the_puppet_rest(puppet, tmp_path):
    motion, a = _single_pose_motion(puppet, tmp_path)
    # the humanoid's shoulders sit 2.4 cm behind its hips, so its torso leans back about 3 degrees
    assert np.abs(a).max() < 4.0
    assert np.degrees(np.arccos(motion.R_world_from_root[0, 1, 1])) < 4.0  # upright
    np.testing.assert_allclose(motion.R_world_from_root[0][:, 2], [0, 0, 1], atol=0.06)  # faces the cameras


@pytest.mark.parametrize("joints, dof, expected", [
    ({"right_knee": math.radians(-60)}, ("r_knee", 0), 60.0),
    ({"left_elbow": math.radians(30)}, ("l_elbow", 0), 30.0),
    ({"left_shoulder": _quat([0, 0, 1], 45)}, ("l_shoulder", 1), -45.0),  # arm forward: negative flexion
    ({"left_shoulder": _quat([1, 0, 0], 45)}, ("l_shoulder", 0), 45.0),  # left arm out to the left (-z)
    ({"right_hip": _quat([0, 0, 1], 40)}, ("r_hip", 1), -40.0),  # leg forward
])
def test_single_joint_turns_land_on_the_matching_puppet_dof(puppet, tmp_path, joints, dof, expected):
    _, a = _single_pose_motion(puppet, tmp_path, **joints)
    k = _dof(puppet, *dof)
    assert a[k] == pytest.approx(expected, abs=4.0)
    others = np.delete(a, k)
    assert np.abs(others).max() < 4.0


def test_a_turned_humanoid_turns_the_root(puppet, tmp_path):
    # a quarter turn about up: the humanoid faces its -z, its left, which is the puppet world's +x
    motion, a = _single_pose_motion(puppet, tmp_path, root=_quat([0, 1, 0], 90))
    np.testing.assert_allclose(motion.R_world_from_root[0][:, 2], [1, 0, 0], atol=0.06)
    assert np.abs(a).max() < 4.0


def _check_retarget(puppet, clip, fps=30.0):
    motion = retarget_deepmimic(puppet, clip, fps=fps)
    assert motion.frames == math.floor(clip.duration_s * fps + 1e-9) + 1 and motion.label == f"deepmimic:{clip.name}"
    lo, hi = _limits(puppet)
    angles = np.array([angles_from_pose(puppet, p) for p in motion.poses])
    assert np.all(angles >= lo - 1e-6) and np.all(angles <= hi + 1e-6)
    assert np.all(np.isfinite(motion.t_world_from_root)) and np.abs(motion.t_world_from_root).max() < 0.1
    assert np.allclose(motion.R_world_from_root @ motion.R_world_from_root.transpose(0, 2, 1), np.eye(3), atol=1e-9)
    # before clipping, every limb segment points where the humanoid's does (in the root frame)
    at, bend = deepmimic_targets(clip, fps=fps)
    R_root, raw = raw_limb_poses(puppet, at, DEEPMIMIC_LIMBS, bend)
    np.testing.assert_allclose(R_root, motion.R_world_from_root)
    skel = Skeleton(puppet)
    worst = 0.0
    for f, pose in enumerate(raw):
        o = skel.forward(pose.R_local)[1]
        for name, (a, b, c) in DEEPMIMIC_LIMBS.items():
            i = puppet.index(name)
            ch = puppet.children(i)[0]
            for x, y, hx, hy in ((i, ch, a, b), (ch, puppet.children(ch)[0], b, c)):
                d1 = (o[y] - o[x]) / np.linalg.norm(o[y] - o[x])
                d2 = R_root[f].T @ (at[hy][f] - at[hx][f])
                worst = max(worst, np.degrees(np.arccos(np.clip(d1 @ d2 / np.linalg.norm(d2), -1, 1))))
    assert worst < 0.5
    return motion, angles


@pytest.mark.parametrize("name", sorted(BUNDLED))
def test_bundled_clips_retarget_within_limits_following_the_limbs(puppet, name):
    motion, angles = _check_retarget(puppet, load_deepmimic(BUNDLED[name]))
    knees = angles[:, [_dof(puppet, "l_knee"), _dof(puppet, "r_knee")]]
    assert np.degrees(knees.max()) > 30  # the knees bend in every one of them


@needs_shared
@pytest.mark.parametrize("name", ALL_CLIPS)
def test_every_shared_clip_retargets_within_limits_following_the_limbs(puppet, name):
    _check_retarget(puppet, load_deepmimic(SHARED / f"{name}.txt"))


@needs_shared
def test_a_cartwheel_turns_the_figure_over(puppet):
    motion = retarget_deepmimic(puppet, load_deepmimic(SHARED / "cartwheel.txt"))
    up_y = motion.R_world_from_root[:, 1, 1]
    assert up_y[0] > 0.9 and up_y.min() < -0.5  # upright, then upside down, not flattened


def test_the_kick_leans_the_root_back(puppet):
    motion = retarget_deepmimic(puppet, load_deepmimic(BUNDLED["kick"]))
    tilt = np.degrees(np.arccos(motion.R_world_from_root[:, 1, 1]))
    assert tilt[0] < 20 and tilt.max() > 60  # from a slight crouch to leaning far back


@pytest.mark.parametrize("fps", [5.0, 10.0])
def test_low_frame_rates_give_fewer_frames_and_bigger_steps(puppet, fps):
    clip = load_deepmimic(BUNDLED["punch"])
    fast = retarget_deepmimic(puppet, clip, fps=30.0)
    slow = retarget_deepmimic(puppet, clip, fps=fps)
    assert fast.frames == 64 and slow.frames == math.floor(clip.duration_s * fps) + 1 and slow.fps == fps
    skel = Skeleton(puppet)

    def step(m):
        P = np.array([skel.forward(p.R_local)[1] for p in m.poses])
        return np.linalg.norm(np.diff(P, axis=0), axis=2).max(axis=1).mean()

    assert step(slow) > 0.6 * (30.0 / fps) * step(fast)
    # the same instants agree whatever the rate
    k = int(30.0 / fps)
    for f in range(slow.frames):
        np.testing.assert_allclose(slow.poses[f].R_local, fast.poses[f * k].R_local, atol=1e-9)


def test_speed_stretches_the_clip(puppet):
    clip = load_deepmimic(BUNDLED["walk"])
    assert retarget_deepmimic(puppet, clip, fps=10.0, speed=0.5).frames == math.floor(clip.duration_s * 20) + 1
    with pytest.raises(ValueError, match="speed"):
        retarget_deepmimic(puppet, clip, speed=0.0)
    with pytest.raises(ValueError, match="fps"):
        retarget_deepmimic(puppet, clip, fps=-1)


def test_clip_folder_from_the_environment(tmp_path, monkeypatch):
    (tmp_path / "deepmimic").mkdir()
    _write(tmp_path / "deepmimic", [_row(), _row()], name="wave.txt")
    monkeypatch.setenv("PUPPETCAM_MOTION_DIR", str(tmp_path))
    assert deepmimic_dir() == tmp_path / "deepmimic"
    assert [p.name for p in deepmimic_clips()] == ["wave.txt"]
    assert find_deepmimic_clip("wave").name == "wave.txt"
    assert find_deepmimic_clip("kick") == BUNDLED["kick"]  # the bundled ones stay reachable
    with pytest.raises(ValueError, match="no DeepMimic clip 'cartwheel'; there are kick, punch, walk, wave"):
        find_deepmimic_clip("cartwheel")
    monkeypatch.setenv("PUPPETCAM_MOTION_DIR", str(tmp_path / "elsewhere"))
    with pytest.raises(FileNotFoundError, match="PUPPETCAM_MOTION_DIR"):
        deepmimic_clips()
    assert find_deepmimic_clip("walk") == BUNDLED["walk"]  # falls back on the bundled clips


@needs_shared
def test_the_shared_folder_is_found_beside_the_repository(monkeypatch):
    monkeypatch.delenv("PUPPETCAM_MOTION_DIR", raising=False)
    assert [p.stem for p in deepmimic_clips()] == list(ALL_CLIPS)
    assert deepmimic_dir().resolve() == SHARED.resolve()


def test_synth_command_renders_a_deepmimic_clip_with_credit(tmp_path):
    out = tmp_path / "sess"
    assert main(["synth", "--motion", "deepmimic:kick", "--cameras", "1", "--width", "160", "--height", "120",
                 "--fps", "5", "--out", str(out), "--no-clutter"]) == 0
    doc = json.loads((out / "truth.json").read_text())
    assert doc["motion"] == "deepmimic:kick" and doc["frames"] == 8
    assert "DeepMimic" in doc["credit"] and "zlib" in doc["credit"]


def test_synth_command_names_an_unknown_clip(tmp_path, capsys):
    assert main(["synth", "--motion", "deepmimic:moonwalk", "--out", str(tmp_path / "x")]) == 2
    assert "no DeepMimic clip 'moonwalk'" in capsys.readouterr().err

