"""Recordings that survive SIGKILL: timestamp files, the recorder's lock, and rebuilding a session from what a
killed recorder left."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from puppetcam.capture import MemorySource, MultiCapture, SessionWriter, load_session, open_session, record
from puppetcam.capture.avi import count_avi_frames
from puppetcam.capture.recovery import read_timestamps, recording_in_progress, recover_session
from video_helpers import frame_number, numbered_image, write_video

HERE = Path(__file__).resolve().parent


def decodable_frames(path):
    """Frames OpenCV decodes from the file in order (the torn last frame of a killed recording included)."""
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    n = 0
    while cap.isOpened() and cap.read()[0]:
        n += 1
    cap.release()
    return n


def replay_frames(folder):
    """Per camera: (set index, timestamp, frame number shown) of every replayed frame."""
    got = {}
    with open_session(folder) as replay:
        for frameset in replay:
            for cid, frame in zip(frameset.camera_ids, frameset.frames):
                got.setdefault(cid, [])
                if frame is not None:
                    got[cid].append((frameset.index, frame.timestamp_s, frame_number(frame.image)))
    return got


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("delay_s", [0.0, 0.25, 0.7, 1.6])
def test_a_killed_recorder_replays_every_frame_that_reached_the_disk(tmp_path, delay_s):
    take = tmp_path / "take"
    progress = tmp_path / "progress"
    proc = subprocess.Popen([sys.executable, str(HERE / "record_child.py"), str(take), "fast", str(progress)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "recording", proc.stderr.read()
        time.sleep(delay_s)
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert json.loads((take / "session.json").read_text())["complete"] is False  # written at the start
    on_disk = {cid: decodable_frames(take / f"{cid}.avi") for cid in ("cam0", "cam1")}
    session = load_session(take)
    assert session.recovered and not session.complete
    got = replay_frames(take)
    for cid, frames in got.items():
        # every frame that reached the video whole is replayed; only the one the kill cut in half may be lost
        assert len(frames) >= on_disk[cid] - 1, (cid, len(frames), on_disk)
        assert len(frames) == count_avi_frames(take / f"{cid}.avi")
        assert all(shown == s % 1024 for s, _, shown in frames)  # each frame in its own set
        stamps = [t for _, t, _ in frames]
        assert all(b > a for a, b in zip(stamps, stamps[1:]))
    # what was lost is what the encoders had not written out: their queues (half a second) and buffers
    captured = progress.stat().st_size
    assert captured - min((len(f) for f in got.values()), default=0) <= 60 + 10
    # the rebuilt manifest was saved: the next load does not rebuild it again
    assert json.loads((take / "session.json").read_text())["recovered"] is True
    assert load_session(take).sets == session.sets


def _stopped_session(folder, n=40):
    """A clean recording of two cameras (cam1 misses set 15), then made to look like a killed one: the manifest as
    written at the start (no sets), the timestamp files the encoders wrote, cam1's video cut mid-frame."""
    good = MemorySource(render=numbered_image, n_frames=n, camera_id="cam0")
    cams = MultiCapture([good, MemorySource(render=lambda i: numbered_image(i, shade=40), n_frames=n,
                                            camera_id="cam1")])
    with cams as multi, SessionWriter(folder, multi.properties(), fps=30.0) as writer:
        for frameset in multi:
            if frameset.index == 15:
                frameset = type(frameset)(15, frameset.camera_ids, (frameset.frames[0], None), 0.0, ())
            writer.write(frameset)
    doc = json.loads((folder / "session.json").read_text())
    for cam in doc["cameras"]:
        stamps = cam["timestamps_s"]
        lines = [f"{k}\t{t:.6f}" for k, t in enumerate(stamps) if t is not None]
        (folder / cam["timestamps_file"]).write_text("# puppetcam.timestamps 1\n" + "\n".join(lines) + "\n")
        cam["timestamps_s"] = []
    doc.update(complete=False, sets=0)
    (folder / "session.json").write_text(json.dumps(doc))
    return folder


def _cut(video, frames_kept):
    """Cut an AVI inside frame ``frames_kept`` (as a kill does)."""
    data = video.read_bytes()
    starts = [i for i in range(len(data) - 10) if data[i:i + 4] == b"00dc" and data[i + 8:i + 10] == b"\xff\xd8"]
    video.write_bytes(data[:starts[frames_kept] + 100])


def test_recover_a_session_from_its_videos_and_timestamp_files(tmp_path, caplog):
    folder = _stopped_session(tmp_path / "take")
    _cut(folder / "cam1.avi", 30)  # cam1 holds frames 0-29 = sets 0-14 and 16-30
    session = recover_session(folder, save=False)
    assert session.recovered and not session.complete and session.sets == 40
    cam0, cam1 = session.cameras
    np.testing.assert_allclose(cam0.timestamps_s, np.arange(40) / 30.0, atol=1e-6)
    assert cam1.frames == 30 and np.isnan(cam1.timestamps_s[15]) and np.isnan(cam1.timestamps_s[31:]).all()
    assert "did not finish cleanly" in caplog.text
    assert json.loads((folder / "session.json").read_text())["sets"] == 0  # save=False left the folder alone
    got = replay_frames(folder)
    assert [s for s, _, _ in got["cam0"]] == list(range(40))
    assert [s for s, _, _ in got["cam1"]] == [s for s in range(31) if s != 15]
    assert all(shown == s for frames in got.values() for s, _, shown in frames)
    with open_session(folder) as replay:  # the cut-off frames were never in the session: nobody fell out
        assert not any(any(fs.missing) for fs in replay)


def test_a_torn_or_damaged_timestamp_file_keeps_what_comes_before(tmp_path, caplog):
    path = tmp_path / "cam0.timestamps.tsv"
    path.write_text("# puppetcam.timestamps 1\n0\t0.0\n1\t0.033\n2\t0.0")  # killed while writing line 4
    sets, times = read_timestamps(path)
    assert sets.tolist() == [0, 1] and times.tolist() == [0.0, 0.033]
    path.write_bytes(b"# puppetcam.timestamps 1\n0\t0.0\n1\t0.5\n2\t0.1\n3\t0.6\n")  # goes back in time
    assert read_timestamps(path)[0].tolist() == [0, 1] and "line 4" in caplog.text
    path.write_bytes(b"# puppetcam.timestamps 1\n0\t0.0\n\xff\xfe\tnan\n")
    assert read_timestamps(path)[0].tolist() == [0]
    path.write_bytes(b"# puppetcam.timestamps 1\n0\t0.0\n9000000000\t0.1\n")  # a damaged set number
    assert read_timestamps(path)[0].tolist() == [0]
    path.write_bytes(b"not ours\n0\t0.0\n")
    assert read_timestamps(path)[0].tolist() == []


def test_a_recording_in_progress_is_not_rebuilt(tmp_path):
    folder = tmp_path / "take"
    cams = MultiCapture([MemorySource(render=numbered_image, n_frames=100, camera_id="cam0")])
    with cams as multi:
        writer = SessionWriter(folder, multi.properties(), fps=30.0)
        with writer:
            record(multi, writer, max_sets=10)
            writer.flush()
            assert recording_in_progress(folder)
            session = load_session(folder)  # what the manifest says so far, and nothing is rewritten
            assert not session.complete and not session.recovered and session.sets == 10
            assert "recovered" not in json.loads((folder / "session.json").read_text())
    assert not recording_in_progress(folder)
    assert load_session(folder).complete


def test_a_video_with_no_frames_on_disk_replays_as_empty(tmp_path):
    folder = _stopped_session(tmp_path / "take", n=5)
    (folder / "cam0.avi").write_bytes(b"")  # killed before the muxer wrote anything out
    (folder / "cam1.avi").write_bytes(b"")
    session = load_session(folder)
    assert session.recovered and session.sets == 0
    assert replay_frames(folder) == {}


def test_avi_frame_count_without_decoding(tmp_path):
    video = write_video(tmp_path / "v.avi", 12)
    assert count_avi_frames(video) == 12
    _cut(video, 7)
    assert count_avi_frames(video) == 7
    assert count_avi_frames(write_video(tmp_path / "v.mkv", 3)) is None
    data = bytearray(video.read_bytes())
    i = data.find(b"00dc", 2000)
    data[i:i + 4] = b"\x00\x01\x02\x03"  # a damaged chunk header: only decoding can tell what follows
    video.write_bytes(bytes(data))
    assert count_avi_frames(video) is None


def test_damaged_timestamp_files_never_break_the_recovery(tmp_path):
    folder = _stopped_session(tmp_path / "take", n=12)
    originals = {p: p.read_bytes() for p in folder.glob("*.timestamps.tsv")}
    rng = np.random.default_rng(3)
    for _ in range(200):
        for path, data in originals.items():
            data = bytearray(data)
            for _ in range(int(rng.integers(0, 4))):
                pos = int(rng.integers(len(data)))
                data[pos:pos + int(rng.integers(1, 4))] = bytes(rng.integers(0, 256, int(rng.integers(0, 4)),
                                                                             dtype=np.uint8))
            path.write_bytes(bytes(data))
        session = recover_session(folder, save=False)
        assert session.recovered and session.sets <= 12 + 2_000_000
        for cam in session.cameras:
            stamps = cam.timestamps_s[np.isfinite(cam.timestamps_s)]
            assert cam.frames <= 12 and np.all(np.diff(stamps) >= 0) and not np.isinf(cam.timestamps_s).any()


def test_a_killed_session_can_be_recorded_over(tmp_path):
    folder = _stopped_session(tmp_path / "take", n=8)
    (folder / ".recording.lock").write_text("12345\n")  # left by the killed recorder, no longer held
    cams = MultiCapture([MemorySource(render=numbered_image, n_frames=3, camera_id="cam0")])
    with cams as multi, SessionWriter(folder, multi.properties(), fps=30.0, overwrite=True) as writer:
        record(multi, writer)
    assert not list(folder.glob("*.timestamps.tsv")) and not (folder / ".recording.lock").exists()
    session = load_session(folder)
    assert session.complete and session.sets == 3 and session.camera_ids == ("cam0",)
