"""`puppetcam record` through its argparse registration (and once through the real entry point)."""

import argparse
import signal
import subprocess
import sys
import time

import cv2
import numpy as np
import pytest

from puppetcam.capture import load_session, open_session
from puppetcam.cli import record as record_cli
from video_helpers import frame_number, numbered_image, write_video


def run_cli(*argv):
    parser = argparse.ArgumentParser(prog="puppetcam")
    sub = parser.add_subparsers(dest="command", required=True)
    record_cli.register(sub)
    args = parser.parse_args([str(a) for a in argv])
    return args.func(args)


def test_record_from_files_into_a_session(tmp_path, capsys):
    a = write_video(tmp_path / "a.avi", 15)
    b = write_video(tmp_path / "b.avi", 10)
    calib = tmp_path / "cam1.yaml"
    calib.write_text("%YAML:1.0\n")
    out = tmp_path / "session"
    assert run_cli("record", "--camera", a, "--camera", b, "--out", out, "--codec", "ffv1",
                   "--calibration", f"cam1={calib}", "--quiet") == 0
    printed = capsys.readouterr()
    assert f"recorded 15 sets into {out}" in printed.out and "cam1: 10 frames, 0 missing" in printed.out
    assert "cam0: " in printed.err and "160x120" in printed.err
    session = load_session(out)
    assert session.complete and session.sets == 15 and session.camera("cam1").calibration.name == "cam1.calib.yaml"
    with open_session(out) as replay:
        got = [[None if f is None else frame_number(f.image) for f in s.frames] for s in replay]
    assert got == [[i, i if i < 10 else None] for i in range(15)]


@pytest.mark.parametrize("argv,match", [
    (["--calibration", "cam5=x.yaml"], "unknown camera 'cam5'"),
    (["--calibration", "x.yaml"], "expects CAM=VALUE"),
    (["--width", "640"], "--width set a camera's mode and cannot apply to"),
    (["--seconds", "0"], "--seconds must be positive"),
])
def test_record_option_errors(tmp_path, argv, match):
    a = write_video(tmp_path / "a.avi", 3)
    with pytest.raises(ValueError, match=match):
        run_cli("record", "--camera", a, "--out", tmp_path / "s", *argv)


def test_entry_point_prints_one_line_naming_the_missing_camera(tmp_path):
    missing = tmp_path / "gone.avi"
    proc = subprocess.run([sys.executable, "-m", "puppetcam", "record", "--camera", str(missing), "--out",
                           str(tmp_path / "s")], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and str(missing) in lines[0] and "no such file" in lines[0]
    assert lines[0].startswith("puppetcam record: error:")


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGKILL], ids=["sigterm", "sigkill"])
def test_the_record_command_stopped_or_killed_leaves_a_session_that_replays(tmp_path, signum):
    rng = np.random.default_rng(1)
    noise = rng.integers(0, 255, (240, 640, 3), dtype=np.uint8)
    video = tmp_path / "long.avi"
    writer = cv2.VideoWriter(str(video), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (640, 480))
    for i in range(240):  # encoding these takes the recorder a few seconds
        image = numbered_image(i, (640, 480))
        image[240:] = noise
        writer.write(image)
    writer.release()
    out = tmp_path / "take"
    proc = subprocess.Popen([sys.executable, "-m", "puppetcam", "record", "--camera", str(video), "--out", str(out),
                             "--codec", "ffv1", "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        stamps = out / "cam0.timestamps.tsv"
        deadline = time.monotonic() + 60
        while proc.poll() is None and time.monotonic() < deadline:
            if stamps.is_file() and stamps.read_text().count("\n") > 20:
                break
            time.sleep(0.02)
        proc.send_signal(signum)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    if signum == signal.SIGTERM:
        assert proc.returncode == 0, stderr
        assert "recorded" in stdout
    session = load_session(out)
    assert session.complete or (signum == signal.SIGKILL and session.recovered)
    assert session.sets > 5  # the frames the encoder had not written out are lost with the process
    with open_session(out) as replay:
        shown = [frame_number(s["cam0"].image) for s in replay]
    assert shown == list(range(session.sets))
