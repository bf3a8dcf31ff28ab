"""``puppetcam replay --stream``: every solved frame and every key reaches a listener, at the recording's pace;
a port in use is a one-line error before any work."""

import json
import socket
import subprocess
import sys

import puppetcam
from puppetcam.cli import main
from puppetcam.stream import Publisher, parse_message


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_replay_streams_every_frame_and_key(tmp_path):
    port = _free_port()
    session = puppetcam.data.sample_session("keyframes")
    proc = subprocess.Popen([sys.executable, "-m", "puppetcam", "replay", str(session), "--out", str(tmp_path / "o"),
                             "--stream", f"127.0.0.1:{port}", "--stream-wait", "60", "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert proc.stdout.readline().startswith(f"streaming on 127.0.0.1:{port}")
    sock = socket.create_connection(("127.0.0.1", port), timeout=60)
    buf = b""
    while True:
        data = sock.recv(1 << 16)
        if not data:
            break
        buf += data
    sock.close()
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 0, out
    msgs, n = [], None
    for line in buf.split(b"\n")[:-1]:
        m = parse_message(line, n_joints=n)
        n = n or len(m["puppet"]["joints"])
        msgs.append(m)
    assert msgs[0]["type"] == "hello" and msgs[-1]["type"] == "bye"
    poses = [m for m in msgs if m["type"] == "pose"]
    keys = [m for m in msgs if m["type"] == "key"]
    assert [p["frame"] for p in poses] == list(range(90)) and all(p["ok"] for p in poses)
    project = puppetcam.load_project(tmp_path / "o" / "animation.puppetcam")
    assert [k["time_s"] for k in keys] == [round(k.time_s, 6) for k in project.timeline]
    seqs = [m["seq"] for m in poses + keys]
    assert sorted(seqs) == list(range(len(seqs)))
    # paced at the recording's 30 fps: 90 frames take about 3 s
    span = poses[-1]["stamp"] - poses[0]["stamp"]
    assert 2.5 < span < 30, span
    assert "streamed 90 poses and 4 keys" in out


def test_a_port_in_use_stops_replay_with_one_line(tmp_path, capsys, puppet):
    with Publisher(puppet, port=0) as pub:
        code = main(["replay", str(puppetcam.data.sample_session("keyframes")), "--out", str(tmp_path / "o"),
                     "--stream", str(pub.port), "--quiet"])
    assert code == 2
    err = capsys.readouterr().err
    assert f"cannot stream on 127.0.0.1:{pub.port}: the port is in use" in err
    assert not (tmp_path / "o" / "animation.puppetcam").exists()


def test_the_blender_addon_command_writes_the_zip(tmp_path, capsys):
    import zipfile
    assert main(["blender-addon", "--out", str(tmp_path / "live.zip")]) == 0
    assert "blender_manifest.toml" in zipfile.ZipFile(tmp_path / "live.zip").namelist()
    assert main(["blender-addon", "--out", str(tmp_path / "live.txt")]) == 2
    assert "must name a .zip" in capsys.readouterr().err
