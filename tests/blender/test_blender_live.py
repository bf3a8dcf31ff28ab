"""The Blender add-on with the real Blender (bpy 5.0 as a module), each run in a subprocess: it registers, follows
a puppetcam publisher's poses on an armature built from the puppet, on Mixamo-like and Rigify-like rigs with other
rest poses, keys at the right frame, survives the stream dropping and coming back."""

import time

import numpy as np
import pytest

from puppetcam.model.kinematics import Skeleton
from puppetcam.stream import Publisher
from blender_helpers import C, finish, fk_blender, needs_bpy, random_poses, start_blender

pytestmark = needs_bpy
SCALE = 6.0


def stream(pub, poses, *, rate_hz=100.0, first_seq_time=0.0):
    for k, (R_local, R, t) in enumerate(poses):
        pub.publish_pose(R_local, R, t, time_s=first_seq_time + k / rate_hz, frame=k)
        time.sleep(1.0 / rate_hz)


@pytest.fixture(scope="module")
def follow_run(tmp_path_factory, puppet):
    """One Blender run: 40 random poses streamed; the puppet's armature and the two other rigs follow."""
    folder = tmp_path_factory.mktemp("bl_follow")
    poses = random_poses(puppet, 40, np.random.default_rng(11))
    with Publisher(puppet, port=0) as pub:
        proc, out = start_blender(folder, pub.port, scale=SCALE, last_seq=len(poses) - 1, rigs=["mixamo", "rigify"])
        assert pub.wait_for_clients(1, 60), "Blender did not connect"
        time.sleep(0.5)  # the armature is built from the hello
        stream(pub, poses)
        report = finish(proc, out)
    return report, poses


def test_the_addon_registers_and_unregisters(follow_run):
    report, _ = follow_run
    assert report["unregistered"]
    assert report["timer"] == [True, 0.005] and report["timer_after_disconnect"] is None
    assert report["tick_errors"] == 0, report.get("last_tick_error")
    assert report["client"]["malformed"] == 0 and report["client"]["refused"] == 0


def test_the_puppets_armature_follows_forward_kinematics(follow_run, puppet):
    report, poses = follow_run
    sk = Skeleton(puppet)
    applied = report["applied"]
    assert len(applied) >= 10, f"only {len(applied)} of {len(poses)} poses applied"
    assert f"1:{len(poses) - 1}" in applied  # the last one
    worst = 0.0
    for key, bones in applied.items():
        seq = int(key.split(":")[1])
        want = fk_blender(sk, *poses[seq], SCALE)
        got = np.array([bones[n][0] for n in puppet.joint_names])
        worst = max(worst, np.abs(got - want).max())
    assert worst < 1e-4, worst


LIMBS = {"mixamo": {"l_shoulder": "mixamorig:LeftArm", "l_elbow": "mixamorig:LeftForeArm",
                    "r_shoulder": "mixamorig:RightArm", "r_elbow": "mixamorig:RightForeArm",
                    "l_hip": "mixamorig:LeftUpLeg", "l_knee": "mixamorig:LeftLeg",
                    "r_hip": "mixamorig:RightUpLeg", "r_knee": "mixamorig:RightLeg", "pelvis": "mixamorig:Hips",
                    "chest": "mixamorig:Spine2"},
         "rigify": {"l_shoulder": "DEF-upper_arm.L", "l_elbow": "DEF-forearm.L", "r_shoulder": "DEF-upper_arm.R",
                    "r_elbow": "DEF-forearm.R", "l_hip": "DEF-thigh.L", "l_knee": "DEF-shin.L",
                    "r_hip": "DEF-thigh.R", "r_knee": "DEF-shin.R", "pelvis": "DEF-spine", "chest": "DEF-spine.003"}}


@pytest.mark.parametrize("rig", list(LIMBS))
def test_other_rigs_reproduce_the_limb_directions(follow_run, puppet, rig):
    """A T-posed Mixamo-like and a 45-degree-armed Rigify-like rig, other proportions and bone rolls: every limb
    points the puppet's way within 1 degree."""
    report, poses = follow_run
    sk = Skeleton(puppet)
    states = report["rigs"][rig]
    assert len(states) >= 10
    worst = 0.0
    for key, bones in states.items():
        seq = int(key.split(":")[1])
        P = fk_blender(sk, *poses[seq], 1.0)
        for joint, bone in LIMBS[rig].items():
            j = puppet.index(joint)
            child = puppet.children(j)[0]
            want = P[child] - P[j]
            head, tail = np.array(bones[bone])
            got = tail - head
            cos = want @ got / np.linalg.norm(want) / np.linalg.norm(got)
            worst = max(worst, np.degrees(np.arccos(np.clip(cos, -1, 1))))
    assert worst < 1.0, worst


def test_a_key_event_keys_the_mapped_bones_at_the_current_frame(tmp_path, puppet):
    from puppetcam.timeline.keyframe import keyframe_from_pose
    from puppetcam.model.kinematics import Pose

    poses = random_poses(puppet, 12, np.random.default_rng(12))
    R_local, R, t = poses[5]
    key = keyframe_from_pose(2.5, Pose(R_local, np.zeros(len(puppet.joints))), R_world_from_root=R,
                             t_world_from_root=t)
    with Publisher(puppet, port=0) as pub:
        proc, out = start_blender(tmp_path, pub.port, scale=SCALE, last_seq=len(poses), frame=17, evaluate_frame=17)
        assert pub.wait_for_clients(1, 60)
        time.sleep(0.5)
        stream(pub, poses[:5])
        pub.publish_key(key)  # seq 5
        stream(pub, poses[6:])  # other poses after it: the key keeps the key's pose
        pub.publish_pose(*poses[0], time_s=1.0)  # seq 12, the last
        report = finish(proc, out)
    assert report["keys"] == 1 and report["last_key_frame"] == 17
    assert set(report["key_channels"]) == set(puppet.joint_names)
    assert all(frames == [17.0] for frames in report["key_channels"].values()), report["key_channels"]
    # played back at frame 17, the armature stands in the key's pose
    want = fk_blender(Skeleton(puppet), R_local, R, t, SCALE)
    got = np.array([report["evaluated"][n][0] for n in puppet.joint_names])
    assert np.abs(got - want).max() < 1e-4


def test_the_stream_dropping_and_coming_back_leaves_blender_following(tmp_path, puppet):
    rng = np.random.default_rng(13)
    first, second = random_poses(puppet, 10, rng), random_poses(puppet, 15, rng)
    with Publisher(puppet, port=0) as pub:
        port = pub.port
        proc, out = start_blender(tmp_path, port, scale=SCALE, last_seq=len(second) - 1, sessions=2, timeout_s=40)
        assert pub.wait_for_clients(1, 60)
        time.sleep(0.5)
        stream(pub, first)
    time.sleep(1.5)  # no puppetcam: Blender keeps waiting (and working)
    with Publisher(puppet, port=port) as pub2:
        assert pub2.wait_for_clients(1, 10), "Blender did not reconnect"
        time.sleep(0.3)
        stream(pub2, second)
        report = finish(proc, out)
    assert report["tick_errors"] == 0, report.get("last_tick_error")
    assert len(report["sessions"]) == 2 and report["client"]["connections"] >= 2
    sk = Skeleton(puppet)
    later = {int(k.split(":")[1]): v for k, v in report["applied"].items() if k.startswith("2:")}
    assert len(later) >= 5 and len(second) - 1 in later
    for seq, bones in later.items():
        got = np.array([bones[n][0] for n in puppet.joint_names])
        assert np.abs(got - fk_blender(sk, *second[seq], SCALE)).max() < 1e-4


def _puppet_with_a_tail(puppet):
    from dataclasses import replace
    tail = replace(puppet.joints[1], name="tail", parent=0, offset_m=np.array([0.0, -0.02, -0.03]))
    return replace(puppet, name="tailed", joints=puppet.joints + (tail,), _index={})


def test_bad_messages_are_skipped_and_counted_and_blender_goes_on(tmp_path, puppet):
    """A fake puppetcam sends garbage, a wrong shape, a newer version, bytes that are not UTF-8, a line cut off by
    the connection ending; then, on a second connection, good poses. A puppet joint the Mixamo map lacks and a
    mapped bone the rig lacks are reported."""
    import socket

    from puppetcam.stream import protocol

    tailed = _puppet_with_a_tail(puppet)
    sk = Skeleton(tailed)
    poses = [(np.concatenate([R_local, np.eye(3)[None]]), R, t)
             for R_local, R, t in random_poses(puppet, 3, np.random.default_rng(14))]

    def pose_line(seq, k):
        msg = protocol.plain_pose_message(sk, seq, time.time(), protocol.PlainPose(*poses[k], time_s=seq / 60))
        return protocol.encode(msg)
    hello = protocol.encode(protocol.hello_message(tailed, session="fake"))
    newer = b'{"v":2,"type":"pose","seq":3,"stamp":0,"ok":true}\n'
    bad = [b"not json at all\n", b"[1, 2, 3]\n", b'{"v":1,"type":"pose","seq":1,"stamp":0,"ok":true,'
           b'"q_wxyz":[[1,0,0]],"positions_m":[],"root":{}}\n', b'{"v":1,"type":"dance"}\n', b"\xff\xfe\xfd\n", newer]
    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]
    proc, out = start_blender(tmp_path, port, scale=SCALE, last_seq=7, rigs=["mixamo"],
                              drop_bones=["mixamorig:LeftFoot"])
    server.settimeout(60)
    conn, _ = server.accept()
    conn.sendall(hello)
    time.sleep(0.5)
    for line in bad:
        conn.sendall(line)
    conn.sendall(pose_line(5, 0))
    time.sleep(0.3)
    conn.sendall(pose_line(6, 1)[:40])  # cut off
    conn.close()
    conn, _ = server.accept()  # the add-on reconnects
    conn.sendall(hello + pose_line(7, 2))
    report = finish(proc, out)
    conn.close()
    server.close()
    client = report["client"]
    assert client["malformed"] >= 5 and client["refused"] == 1 and client["truncated"] == 1, client
    assert client["connections"] == 2
    assert report["tick_errors"] == 0, report.get("last_tick_error")
    assert {"1:5", "1:7"} <= set(report["applied"])
    unmapped, missing, unknown = report["reports"]["mixamo"]
    assert unmapped == ["tail"] and missing == ["mixamorig:LeftFoot"] and unknown == []
    bones = report["applied"]["1:7"]
    got = np.array([bones[n][0] for n in tailed.joint_names])
    assert np.abs(got - fk_blender(sk, *poses[2], SCALE)).max() < 1e-4


def test_the_stream_benchmark_runs_and_accounts_for_every_pose(puppet):
    """`puppetcam bench stream` on a short run: its report adds up (timings are the bench's business, not ours)."""
    from puppetcam.bench import stream as bench
    r = bench.run(puppet, seconds=1.0, fast_seconds=0.5)
    assert r["frames_at_60"] == 60
    assert 0 < r["applied_at_60"] <= r["delivered_at_60"] <= r["frames_at_60"]
    assert r["drops_at_60"] == r["publisher_drops_at_60"] + r["frames_at_60"] - r["delivered_at_60"]
    assert r["superseded_at_60"] == r["delivered_at_60"] - r["applied_at_60"]
    assert r["publish_us_median"] > 0 and r["latency_ms_median"] > 0 and r["malformed"] == 0
    assert "latency solved -> applied in bpy" in bench.format_table(r)
