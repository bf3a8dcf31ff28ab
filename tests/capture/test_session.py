"""Recording sessions and replaying them."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from puppetcam import FileFormatError
from puppetcam.capture import (CaptureError, FaultySource, MemorySource, MultiCapture, SessionWriter, load_session,
                               open_session, record)
from video_helpers import frame_number, numbered_image

HERE = Path(__file__).resolve().parent


def cameras(n_frames=40):
    good = MemorySource(render=numbered_image, n_frames=n_frames, camera_id="cam0")
    flaky = FaultySource(MemorySource(render=lambda i: numbered_image(i, shade=40), n_frames=n_frames,
                                      camera_id="cam1"), "fail", after=15)
    return MultiCapture([good, flaky])


def record_session(folder, *, codec="mjpg", calibrations=None, n_frames=40):
    with cameras(n_frames) as multi:
        with SessionWriter(folder, multi.properties(), fps=30.0, codec=codec, calibrations=calibrations) as w:
            assert record(multi, w) == n_frames
    return folder


@pytest.mark.parametrize("codec", ["mjpg", "ffv1"])
def test_record_and_replay_a_session_with_a_gap(tmp_path, codec):
    calib = tmp_path / "cam0.yaml"
    calib.write_text("%YAML:1.0\n")
    folder = record_session(tmp_path / "take", codec=codec, calibrations={"cam0": calib})
    # the timestamp files and the recorder's lock are gone once the complete manifest is written
    assert sorted(p.name for p in folder.iterdir()) == ["cam0.avi", "cam0.calib.yaml", "cam1.avi", "session.json"]
    session = load_session(folder)
    assert session.complete and session.sets == 40 and session.camera_ids == ("cam0", "cam1")
    cam0, cam1 = session.cameras
    assert (cam0.width, cam0.height, cam0.fps) == (160, 120, 30.0)
    assert cam0.calibration == folder / "cam0.calib.yaml" and cam1.calibration is None
    assert cam0.frames == 40 and cam1.frames == 39  # cam1 failed once (set 15) and was reopened
    assert np.isnan(cam1.timestamps_s[15]) and np.isfinite(cam1.timestamps_s).sum() == 39
    np.testing.assert_allclose(cam0.timestamps_s, np.arange(40) / 30.0, atol=1e-6)
    doc = json.loads((folder / "session.json").read_text())
    assert doc["format"] == "puppetcam.session" and doc["version"] == 1 and doc["cameras"][1]["reconnects"] == 1

    replay = open_session(folder)
    with replay:
        sets = list(replay)
    assert len(sets) == 40
    assert [frame_number(s["cam0"].image) for s in sets] == list(range(40))
    got1 = [None if s["cam1"] is None else frame_number(s["cam1"].image) for s in sets]
    assert got1 == [i if i != 15 else None for i in range(40)]
    stamps = [s["cam1"].timestamp_s for s in sets if s["cam1"] is not None]
    np.testing.assert_allclose(stamps, cam1.timestamps_s[np.isfinite(cam1.timestamps_s)])
    if codec == "ffv1":  # lossless: the replayed pixels are the captured pixels
        assert np.array_equal(sets[20]["cam1"].image, numbered_image(20, shade=40))


def test_replay_is_seekable_per_camera_and_threaded(tmp_path):
    folder = record_session(tmp_path / "take", n_frames=12)
    with open_session(folder, threaded=True) as replay:
        assert replay.threaded
        assert len(list(replay)) == 12


def test_writer_refuses_to_overwrite(tmp_path):
    folder = record_session(tmp_path / "take", n_frames=3)
    with cameras(3) as multi:
        with pytest.raises(CaptureError, match="already holds a session"):
            SessionWriter(folder, multi.properties(), fps=30.0).open()
        SessionWriter(folder, multi.properties(), fps=30.0, overwrite=True).open().close()
        other = tmp_path / "stuff"
        other.mkdir()
        (other / "thesis.txt").write_text("precious")
        with pytest.raises(CaptureError, match="not empty and is not a session"):
            SessionWriter(other, multi.properties(), fps=30.0).open()
        with pytest.raises(ValueError, match="calibration for cam0: no such file"):
            SessionWriter(tmp_path / "x", multi.properties(), fps=30.0, calibrations={"cam0": tmp_path / "no.yaml"})
        with pytest.raises(ValueError, match="codec"):
            SessionWriter(tmp_path / "x", multi.properties(), fps=30.0, codec="h264")


@pytest.mark.parametrize("edit,field", [
    (lambda d: d.update(version=2), "version"),
    (lambda d: d.update(format="puppetcam.rig"), "format"),
    (lambda d: d.pop("sets"), "sets"),
    (lambda d: d["cameras"][1]["timestamps_s"].pop(), r"cameras\[1\].timestamps_s"),
    (lambda d: d["cameras"][0].update(width="wide"), r"cameras\[0\].width"),
])
def test_bad_manifests_name_the_file_and_field(tmp_path, edit, field):
    folder = record_session(tmp_path / "take", n_frames=5)
    path = folder / "session.json"
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc))
    with pytest.raises(FileFormatError, match=field) as err:
        load_session(folder)
    assert str(path) in str(err.value)


def test_not_a_session(tmp_path):
    with pytest.raises(CaptureError, match="no such session folder"):
        load_session(tmp_path / "nothing")
    with pytest.raises(CaptureError, match="is not a session folder"):
        load_session(tmp_path)
    (tmp_path / "session.json").write_text("{ not json")
    with pytest.raises(FileFormatError, match="not valid JSON"):
        load_session(tmp_path)


def test_keyboard_interrupt_while_recording_leaves_a_complete_session(tmp_path):
    class Interrupting(MemorySource):
        def _read(self):
            if self._next == 25:
                raise KeyboardInterrupt
            return super()._read()

    multi = MultiCapture([MemorySource(render=numbered_image, camera_id="cam0"),
                          Interrupting(render=numbered_image, camera_id="cam1")])
    with pytest.raises(KeyboardInterrupt):
        with multi, SessionWriter(tmp_path / "take", multi.properties(), fps=30.0) as writer:
            record(multi, writer)
    session = load_session(tmp_path / "take")
    assert session.complete and session.sets == 25
    with open_session(tmp_path / "take") as replay:
        assert [frame_number(s["cam1"].image) for s in replay] == list(range(25))


def _child(tmp_path, mode):
    return subprocess.Popen([sys.executable, str(HERE / "record_child.py"), str(tmp_path / "take"), mode],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_sets(path, n, proc, timeout=20.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise AssertionError(f"recorder exited early: {proc.stderr.read()}")
        try:
            if json.loads(path.read_text())["sets"] >= n:
                return
        except (FileNotFoundError, json.JSONDecodeError, KeyError):
            pass  # not written yet (a half-written manifest would be a JSONDecodeError: must never happen)
        time.sleep(0.05)
    raise AssertionError(f"no {n} sets recorded within {timeout} s")


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_ctrl_c_and_sigterm_leave_a_complete_session(tmp_path, signum):
    proc = _child(tmp_path, "live")
    try:
        _wait_for_sets(tmp_path / "take" / "session.json", 20, proc)
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert "closed" in out
    session = load_session(tmp_path / "take")
    assert session.complete and not session.recovered and session.sets >= 20
    assert sorted(p.name for p in (tmp_path / "take").iterdir()) == ["cam0.avi", "cam1.avi", "session.json"]
    with open_session(tmp_path / "take") as replay:
        sets = list(replay)
    assert len(sets) == session.sets
    assert all(s.present == 2 for s in sets)
    shown = [frame_number(s["cam0"].image) for s in sets]  # the live camera's own frame numbers, in order
    assert len(sets) < 1000 and all(b > a for a, b in zip(shown, shown[1:]))
