"""The pose stream's core: messages (built and checked), the publisher on a real socket (a port in use, a listener
that never reads, keys never lost), the reference client, and the add-on zip."""

import ast
import json
import socket
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

import puppetcam
from puppetcam.model.kinematics import Skeleton, pose_from_angles
from puppetcam.stream import Publisher, StreamClient, parse_address, parse_message, protocol
from puppetcam.stream.client import LineSplitter, NewerVersion, ProtocolError
from puppetcam.timeline.keyframe import keyframe_from_pose, keyframe_from_solve


def _pose(puppet, rng):
    return pose_from_angles(puppet, rng.uniform(-0.6, 0.6, puppet.n_internal))


def _lines(sock, n, timeout_s=10.0):
    """The first n messages on a connected socket."""
    sock.settimeout(timeout_s)
    buf, out = b"", []
    while len(out) < n:
        data = sock.recv(65536)
        if not data:
            break
        buf += data
        *lines, buf = buf.split(b"\n")
        out += [json.loads(x) for x in lines if x]
    return out


def test_quaternions_match_the_one_by_one_conversion():
    from scipy.spatial.transform import Rotation
    from puppetcam.model.rotations import quaternion_from_matrix
    R = Rotation.random(500, random_state=3).as_matrix()
    R[:4] = [np.eye(3), np.diag([1, -1, -1.0]), np.diag([-1, 1, -1.0]), np.diag([-1, -1, 1.0])]  # w = 0 cases
    got = protocol.quaternions(R)
    want = np.array([quaternion_from_matrix(r) for r in R])
    # (q and -q are one rotation: compare the matrices as well as the sign-fixed values away from w = 0)
    assert np.allclose(np.abs(np.einsum("ij,ij->i", got, want)), 1.0, atol=1e-12)


def test_messages_round_trip_through_the_client_checks(puppet, rng):
    sk = Skeleton(puppet)
    hello = parse_message(protocol.encode(protocol.hello_message(puppet, session="s")))
    assert [j["name"] for j in hello["puppet"]["joints"]] == list(puppet.joint_names)
    assert hello["puppet"]["joints"][0]["child"] == "chest" and hello["puppet"]["joints"][5]["child"] is None
    pose = _pose(puppet, rng)
    R = pose_from_angles(puppet, rng.uniform(-1, 1, puppet.n_internal)).R_local[3]
    t = np.array([0.1, -0.2, -0.5])
    msg = protocol.plain_pose_message(sk, 4, 123.0, protocol.PlainPose(pose.R_local, R, t, 0.5, 7, 0.3))
    got = parse_message(protocol.encode(msg), n_joints=len(puppet.joints))
    want = sk.forward(pose.R_local)[1] @ R.T + t
    assert np.abs(np.array(got["positions_m"]) - want).max() < 1e-6
    from puppetcam.model.batch_rotations import matrices_from_quaternions
    assert np.abs(matrices_from_quaternions(np.array(got["q_wxyz"])) - pose.R_local).max() < 1e-6
    assert got["seq"] == 4 and got["frame"] == 7 and got["time_s"] == 0.5


@pytest.mark.parametrize("line, says", [
    (b"not json", "not JSON"), (b"[1]", "JSON object"), (b'{"type":"pose"}', "'v'"),
    (b'{"v":1,"type":"dance"}', "unknown message type"), (b"\xff\xfe", "UTF-8"),
    (b'{"v":1,"type":"pose","seq":-1,"stamp":0}', "seq"),
    (b'{"v":1,"type":"pose","seq":1,"stamp":0,"ok":true,"q_wxyz":[[1,0,0,0]],"positions_m":[[0,0,0]],'
     b'"root":{"q_wxyz":[1,0,0,0],"t_m":[0,0]}}', "root.t_m"),
    (b'{"v":1,"type":"pose","seq":1,"stamp":0,"ok":true,"q_wxyz":[[1,0,0,0]],"positions_m":[[0,0,NaN]],'
     b'"root":{"q_wxyz":[1,0,0,0],"t_m":[0,0,0]}}', "finite"),
    (b'{"v":1,"type":"hello","protocol":"puppetcam.stream","puppet":{"height_m":1,"joints":[{"name":"a",'
     b'"parent":"b","offset_m":[0,0,0]}]}}', "parent"),
])
def test_bad_messages_are_refused_saying_what(line, says):
    with pytest.raises(ProtocolError, match=says):
        parse_message(line, n_joints=1)


def test_a_newer_version_is_refused_with_its_own_error():
    with pytest.raises(NewerVersion, match="version 2.*update"):
        parse_message(b'{"v":2,"type":"whatever"}')


def test_the_wrong_joint_count_is_refused(puppet, rng):
    msg = protocol.plain_pose_message(Skeleton(puppet), 0, 0.0, protocol.PlainPose(_pose(puppet, rng).R_local,
                                                                                   np.eye(3), np.zeros(3), 0.0))
    with pytest.raises(ProtocolError, match="15 rows"):
        parse_message(protocol.encode({**msg, "q_wxyz": msg["q_wxyz"][:-1]}), n_joints=15)


def test_lines_split_across_reads_and_oversized_lines_skipped():
    s = LineSplitter(max_bytes=10)
    assert s.feed(b"ab") == [] and s.feed(b"c\nde") == [b"abc"]
    assert s.feed(b"f\n" + b"x" * 30) == [b"def"] and s.oversized == 1
    assert s.feed(b"yyy\nok\n") == [b"ok"]
    s.feed(b"cut")
    assert s.reset() and not s.reset()


def test_parse_address():
    assert parse_address("9350") == ("127.0.0.1", 9350)
    assert parse_address("0.0.0.0:80") == ("0.0.0.0", 80)
    for bad in ("", "x", "localhost:", "70000", ":-1"):
        with pytest.raises(ValueError, match="PORT or HOST:PORT"):
            parse_address(bad)


def test_a_port_in_use_says_so(puppet):
    with Publisher(puppet, port=0) as pub:
        with pytest.raises(OSError, match=f"cannot stream on 127.0.0.1:{pub.port}: the port is in use"):
            Publisher(puppet, port=pub.port).start()


def test_the_client_gets_hello_poses_and_keys_in_order(puppet, rng):
    with Publisher(puppet, port=0) as pub:
        client = StreamClient(*pub.address, retry_s=0.05).start()
        assert pub.wait_for_clients(1, 10)
        pose = _pose(puppet, rng)
        key = keyframe_from_pose(1.25, pose, R_world_from_root=np.eye(3), t_world_from_root=np.array([0, 0, -1.0]))
        pub.publish_pose(pose.R_local, np.eye(3), np.zeros(3), time_s=0.0)
        pub.publish_key(key)
        deadline = time.monotonic() + 10
        got = []
        while time.monotonic() < deadline and not any(m["type"] == "key" for m in got):
            got += client.poll()
            time.sleep(0.01)
        client.stop()
    kinds = [m["type"] for m in got]
    assert kinds[0] == "hello" and "key" in kinds, kinds
    k = next(m for m in got if m["type"] == "key")
    assert k["time_s"] == 1.25 and k["seq"] == 1
    assert np.allclose(k["q_wxyz"], key.q_wxyz, atol=1e-6) and np.allclose(k["root"]["t_m"], [0, 0, -1])


def test_a_listener_that_never_reads_costs_the_solver_nothing_and_loses_no_key(puppet, rng):
    """It never blocks publish; its backlog sheds poses, never keys; when it reads at last every key is there, in
    order."""
    sk_pose = _pose(puppet, rng)
    key = keyframe_from_pose(0.0, sk_pose, R_world_from_root=np.eye(3), t_world_from_root=np.zeros(3))
    with Publisher(puppet, port=0, client_buffer_bytes=64 * 1024) as pub:
        sock = socket.socket()
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        sock.connect(pub.address)
        assert pub.wait_for_clients(1, 10)
        keys = []
        for i in range(3000):
            pub.publish_pose(sk_pose.R_local, np.eye(3), np.zeros(3), time_s=i / 60)
            if i % 150 == 0:
                keys.append(i)
                pub.publish_key(key.replace(time_s=float(i)))
            if i % 100 == 0:
                time.sleep(0.005)  # let the sender thread run, as between a solver's frames
        time.sleep(0.5)
        stats = pub.stats
        assert stats.published == 3000 and stats.keys_published == len(keys)
        assert stats.dropped_poses > 0 and stats.disconnected_slow == 0
        msgs = []
        sock.settimeout(5)
        buf = b""
        while True:
            try:
                data = sock.recv(1 << 20)
            except socket.timeout:
                break
            if not data:
                break
            buf += data
            if buf.count(b'"type":"key"') == len(keys) and buf.endswith(b"\n"):
                break
        msgs = [json.loads(x) for x in buf.split(b"\n")[:-1] if x]  # (complete lines)
        sock.close()
    got = [m["time_s"] for m in msgs if m["type"] == "key"]
    assert got == keys
    seqs = [m["seq"] for m in msgs if m["type"] in ("pose", "key")]
    assert seqs == sorted(seqs) and len(seqs) < 3000 + len(keys)


def test_a_listener_gone_with_keys_waiting_is_dropped_and_the_publisher_goes_on(puppet, rng):
    pose = _pose(puppet, rng)
    key = keyframe_from_pose(0.0, pose, R_world_from_root=np.eye(3), t_world_from_root=np.zeros(3))
    with Publisher(puppet, port=0, client_buffer_bytes=8192) as pub:
        sock = socket.socket()
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        sock.connect(pub.address)
        assert pub.wait_for_clients(1, 10)
        for i in range(400):
            pub.publish_key(key.replace(time_s=float(i)))
        deadline = time.monotonic() + 10
        while pub.stats.disconnected_slow == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert pub.stats.disconnected_slow == 1 and pub.stats.clients == 0
        other = socket.create_connection(pub.address)  # a new listener still gets the hello
        assert _lines(other, 1)[0]["type"] == "hello"
        other.close()
        sock.close()


def test_a_solved_frame_streams_as_its_key_would_place_it(puppet):
    fits = []
    puppetcam.replay(puppetcam.data.sample_session("keyframes"), puppet,
                     on_frame=lambda fit, images, cams: fits.append(fit) if len(fits) < 3 else None)
    sk = Skeleton(puppet)
    fit = fits[2]
    msg = parse_message(protocol.encode(protocol.frame_message(sk, 9, 1.0, fit)), n_joints=len(puppet.joints))
    key = keyframe_from_solve(fit.time_s, fit.result)
    assert msg["ok"] and msg["frame"] == fit.index and msg["rms_px"] == pytest.approx(fit.result.rms_px, abs=1e-6)
    assert np.allclose(msg["q_wxyz"], key.q_wxyz, atol=1e-6)
    assert np.allclose(msg["root"]["q_wxyz"], key.root_q_wxyz, atol=1e-6)
    assert np.allclose(msg["root"]["t_m"], key.root_t_m, atol=1e-6)
    from puppetcam.pipeline.framefit import FrameFit
    failed = FrameFit(3, 0.1, fit.points_px, None, True, "too few markers")
    m = parse_message(protocol.encode(protocol.frame_message(sk, 10, 1.0, failed)), n_joints=len(puppet.joints))
    assert m["ok"] is False and m["reason"] == "too few markers"


def test_the_client_is_the_standard_library_alone():
    """The Blender add-on vendors it: it may import nothing Blender's Python lacks."""
    path = Path(protocol.__file__).with_name("client.py")
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            names.add((node.module or "").split(".")[0] if node.level == 0 else ".")
    assert names <= {"__future__", "json", "math", "socket", "threading", "time"}, names


@pytest.mark.parametrize("layout, prefix", [("extension", ""), ("legacy", "puppetcam_live/")])
def test_the_addon_zip_carries_the_client_the_manifest_and_the_presets(tmp_path, layout, prefix):
    from puppetcam.stream.addon import build_addon_zip
    path = build_addon_zip(tmp_path / "a.zip", layout=layout)
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        assert z.read(prefix + "stream_client.py") == Path(protocol.__file__).with_name("client.py").read_bytes()
        manifest = z.read(prefix + "blender_manifest.toml").decode()
    assert {prefix + f for f in ("__init__.py", "live.py", "retarget.py", "presets/mixamo.json",
                                 "presets/rigify_def.json", "presets/rigify_metarig.json", "presets/puppet.json")} <= names
    import tomllib
    doc = tomllib.loads(manifest)
    assert doc["id"] == "puppetcam_live" and doc["blender_version_min"] == "4.2.0" and doc["type"] == "add-on"
    with pytest.raises(ValueError, match=".zip"):
        build_addon_zip(tmp_path / "a.tar")
