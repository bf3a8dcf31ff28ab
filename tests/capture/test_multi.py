"""Lockstep reading of several sources."""

import threading

import numpy as np
import pytest

from puppetcam.capture import CaptureError, MemorySource, MultiCapture, VideoFileSource
from video_helpers import frame_number, numbered_image, write_video


def numbers(frameset):
    return [None if f is None else frame_number(f.image) for f in frameset.frames]


@pytest.fixture
def two_files(tmp_path):
    return write_video(tmp_path / "a.avi", 20), write_video(tmp_path / "b.avi", 12)


@pytest.mark.parametrize("threaded", [False, True])
def test_lockstep_over_files_of_different_lengths(two_files, threaded):
    a, b = two_files
    multi = MultiCapture([VideoFileSource(a, camera_id="a"), VideoFileSource(b, camera_id="b")], threaded=threaded)
    with multi:
        sets = list(multi)
        stats = multi.stats()
    assert len(sets) == 20
    assert [s.index for s in sets] == list(range(20))
    assert [numbers(s) for s in sets[:12]] == [[i, i] for i in range(12)]
    assert [numbers(s) for s in sets[12:]] == [[i, None] for i in range(12, 20)]
    assert sets[5]["b"].index == 5 and sets[15]["b"] is None
    assert {s.camera_id: s.state for s in stats.cameras} == {"a": "ended", "b": "ended"}
    assert [s.frames for s in stats.cameras] == [20, 12]
    assert all(s.missing == 0 and s.dropped == 0 for s in stats.cameras)
    assert stats.skew_max_s < 1e-3  # same timestamps after alignment
    if threaded:
        assert not [t for t in threading.enumerate() if t.name.startswith("capture-")]


def test_stop_at_first_end(two_files):
    a, b = two_files
    with MultiCapture([VideoFileSource(a, camera_id="a"), VideoFileSource(b, camera_id="b")],
                      stop_at_first_end=True) as multi:
        assert len(list(multi)) == 12


def test_time_offsets_align_recordings_that_did_not_start_together(two_files):
    a, b = two_files
    # b started 0.1 s (3 frames) later than a: a's frame 3 shows the moment of b's frame 0
    multi = MultiCapture([VideoFileSource(a, camera_id="a"), VideoFileSource(b, camera_id="b")],
                         offsets_s={"a": 0.1})
    with multi:
        sets = list(multi)
    assert numbers(sets[0]) == [3, 0]
    assert numbers(sets[11]) == [14, 11]
    assert len(sets) == 17 and numbers(sets[16]) == [19, None]
    # a negative offset: the camera has no frame for the first sets
    with MultiCapture([VideoFileSource(a, camera_id="a"), VideoFileSource(b, camera_id="b")],
                      offsets_s=[0.0, -0.1]) as multi:
        sets = list(multi)
    assert [numbers(s) for s in sets[:4]] == [[0, None], [1, None], [2, None], [3, 0]]
    assert sets[0].status[1].missing == 0  # not a fault: the camera simply had not started


def test_files_at_different_rates_are_aligned_by_time(tmp_path):
    fast = write_video(tmp_path / "fast.avi", 30, fps=30.0)
    slow = write_video(tmp_path / "slow.avi", 15, fps=15.0)
    with MultiCapture([VideoFileSource(fast, camera_id="fast"), VideoFileSource(slow, camera_id="slow")]) as multi:
        sets = list(multi)
    # each set takes the slow camera's frame nearest in time (ties to the later one)
    assert [numbers(s) for s in sets[:6]] == [[0, 0], [1, 1], [2, 1], [3, 2], [4, 2], [5, 3]]
    assert all(n[1] == (n[0] + 1) // 2 for n in map(numbers, sets) if n[1] is not None)
    assert len(sets) == 30


def test_live_sources_are_read_on_threads_with_measured_skew():
    cams = [MemorySource(render=numbered_image, live=True, pace=True, fps=50.0, camera_id=f"cam{i}")
            for i in range(2)]
    with MultiCapture(cams, timeout_s=1.0) as multi:
        assert multi.threaded and multi.live
        sets = [multi.read() for _ in range(10)]
        stats = multi.stats()
    assert all(s.present == 2 for s in sets)
    skews = np.array([s.skew_s for s in sets])
    assert np.all(np.isfinite(skews) & (skews >= 0.0))
    # both are paced on the same 50 fps grid, so the skew is small; one set's can be larger when the machine holds
    # a capture thread back (it did once in ~8 full runs on a loaded 2-core machine): that is the skew measured,
    # not an error, so the typical set is checked
    assert np.median(skews) < 0.02
    assert stats.sets == 10 and stats.skew_mean_s == pytest.approx(skews.mean())


def test_dropped_frames_are_counted_for_live_cameras():
    import time

    cam = MemorySource(render=numbered_image, live=True, pace=True, fps=100.0, camera_id="cam0")
    with MultiCapture([cam], timeout_s=1.0) as multi:
        first = multi.read()["cam0"]
        time.sleep(0.1)  # the caller is busy: about ten frames go by
        second = multi.read()["cam0"]
        status = multi.status()[0]
    assert second.index - first.index >= 5
    # a live camera's drops are counted from gaps in its frames' host timestamps (a real webcam numbers nothing),
    # so on a loaded machine, where a paced frame can come a little late, the count may be one off the true gap
    assert abs(status.dropped - (second.index - first.index - 1)) <= 1
    assert abs(status.dropped - (round((second.timestamp_s - first.timestamp_s) * 100.0) - 1)) <= 2


def test_bad_arguments_and_open_failures(tmp_path, two_files):
    a, _ = two_files
    with pytest.raises(ValueError, match="distinct"):
        MultiCapture([VideoFileSource(a), VideoFileSource(a)])
    with pytest.raises(ValueError, match="unknown cameras"):
        MultiCapture([VideoFileSource(a, camera_id="a")], offsets_s={"z": 1.0})
    with pytest.raises(ValueError, match="non-empty"):
        MultiCapture([])
    missing = tmp_path / "nope.avi"
    multi = MultiCapture([VideoFileSource(a, camera_id="a"), VideoFileSource(missing, camera_id="b")])
    with pytest.raises(CaptureError, match=r"nope\.avi.*b: no such file"):
        multi.open()
    # allow_missing: start with what is there; the missing camera is retried, then given up
    with MultiCapture([VideoFileSource(a, camera_id="a"), VideoFileSource(missing, camera_id="b")],
                      allow_missing=True) as multi:
        sets = list(multi)
    assert len(sets) == 20 and all(s.frames[1] is None for s in sets)
    assert sets[-1].status[1].state == "lost" and "no such file" in sets[-1].status[1].reason
