"""Capture survives cameras that fail, deliver empty frames, raise, or stall; and recovers them."""

import threading
import time

import pytest

from puppetcam.capture import FaultySource, MemorySource, MultiCapture, VideoFileSource
from video_helpers import frame_number, numbered_image, write_video


@pytest.fixture
def files(tmp_path):
    return write_video(tmp_path / "a.avi", 30), write_video(tmp_path / "b.avi", 30)


def numbers(frameset):
    return [None if f is None else frame_number(f.image) for f in frameset.frames]


def run(multi):
    with multi:
        sets = list(multi)
        return sets, {s.camera_id: s for s in multi.status()}


@pytest.mark.parametrize("fault,reason", [
    ("fail", "injected fault: the device stopped delivering frames"),
    ("empty", "delivered an empty frame"),
    ("raise", "unexpected RuntimeError: injected fault: the driver crashed"),
])
@pytest.mark.parametrize("threaded", [False, True])
def test_a_failing_camera_is_dropped_retried_and_resumes_at_the_right_frame(files, fault, reason, threaded):
    a, b = files
    flaky = FaultySource(VideoFileSource(b, camera_id="b"), fault, after=10)
    sets, status = run(MultiCapture([VideoFileSource(a, camera_id="a"), flaky], threaded=threaded))
    assert len(sets) == 30
    assert [numbers(s)[0] for s in sets] == list(range(30))  # the good camera lost nothing
    b_frames = [numbers(s)[1] for s in sets]
    assert b_frames[:10] == list(range(10))
    assert b_frames[10] is None  # the fault
    assert sets[10].status[1].state == "disconnected" and sets[10].status[1].reason == reason
    assert b_frames[11:] == list(range(11, 30))  # reopened and positioned at the current set
    assert status["b"].reconnects == 1 and status["b"].missing == 1 and status["b"].frames == 29
    assert flaky.opens == 2


def test_a_camera_that_never_comes_back_is_given_up_and_the_rest_goes_on(files):
    a, b = files
    dead = FaultySource(VideoFileSource(b, camera_id="b"), "fail", after=5, reopen_failures=1000)
    sets, status = run(MultiCapture([VideoFileSource(a, camera_id="a"), dead], max_retries=4))
    assert [numbers(s)[0] for s in sets] == list(range(30))
    assert [numbers(s)[1] for s in sets[:5]] == list(range(5))
    assert all(s.frames[1] is None for s in sets[5:])
    assert status["b"].state == "lost" and "gave up after 4 failed reopens" in status["b"].reason
    assert dead.opens == 1 + 4


def test_a_fault_that_recurs_after_every_reopen(files):
    a, b = files
    flaky = FaultySource(VideoFileSource(b, camera_id="b"), "fail", after=4, times=None)
    sets, status = run(MultiCapture([VideoFileSource(a, camera_id="a"), flaky]))
    got = [numbers(s)[1] for s in sets]
    assert got.count(None) == 6 and status["b"].reconnects == 6  # fails at sets 4, 9, 14, 19, 24, 29
    assert all(n == i for i, n in enumerate(got) if n is not None)


def test_a_stalled_camera_does_not_block_the_others(files):
    a, b = files
    stalled = FaultySource(VideoFileSource(b, camera_id="b"), "stall", after=8, stall_s=0.6)
    # a blocked thread counts as a failed reopen at every retry (every timeout_s): allow enough of them
    multi = MultiCapture([VideoFileSource(a, camera_id="a"), stalled], threaded=True, timeout_s=0.15,
                         max_retries=20)
    try:
        with multi:
            t0 = time.monotonic()
            sets, waits = [], []
            while True:
                start = time.monotonic()
                frameset = multi.read()
                waits.append(time.monotonic() - start)
                if frameset is None:
                    break
                sets.append(frameset)
            elapsed = time.monotonic() - t0
            status = {s.camera_id: s for s in multi.status()}
    finally:
        stalled.release()
    # camera a raced through its file while b was stalled; any sets after a's end wait for b's retry
    assert [numbers(s)[0] for s in sets[:30]] == list(range(30))
    assert all(s.frames[0] is None for s in sets[30:])
    assert sets[8].frames[1] is None and sets[8].status[1].reason == "no frame within 0.15 s (stalled)"
    assert max(waits) < 0.45  # no read waited for the stall to end (0.6 s)
    assert elapsed < 2.0
    b_frames = [numbers(s)[1] for s in sets]
    assert b_frames[:8] == list(range(8))
    # when the stalled read returned, the camera was reopened and repositioned
    assert status["b"].reconnects == 1 and status["b"].state == "ended"
    assert all(n == i for i, n in enumerate(b_frames) if n is not None)


def test_a_camera_stalled_for_good_is_given_up(files):
    a, b = files
    stalled = FaultySource(VideoFileSource(b, camera_id="b"), "stall", after=3, stall_s=30.0)
    try:
        t0 = time.monotonic()
        sets, status = run(MultiCapture([VideoFileSource(a, camera_id="a"), stalled], threaded=True,
                                        timeout_s=0.1, max_retries=2))
        elapsed = time.monotonic() - t0
    finally:
        stalled.release()
    assert [numbers(s)[0] for s in sets[:30]] == list(range(30))
    assert status["b"].state == "lost" and "gave up after 2 failed reopens" in status["b"].reason
    assert elapsed < 5.0


def test_live_camera_unplugged_and_replugged_is_retried_on_its_interval():
    cams = [MemorySource(render=numbered_image, live=True, pace=True, fps=100.0, camera_id=f"cam{i}")
            for i in range(2)]
    cams[1] = FaultySource(cams[1], "fail", after=5, reopen_failures=2)
    with MultiCapture(cams, timeout_s=0.5, retry_interval_s=0.05) as multi:
        assert multi.max_retries is None  # live cameras are retried forever by default
        states = []
        t0 = time.monotonic()
        while time.monotonic() - t0 < 0.6:
            frameset = multi.read()
            states.append(frameset.status[1].state)
            assert frameset.frames[0] is not None  # the healthy camera never missed a set
        status = multi.status()[1]
    assert "disconnected" in states and states[-1] == "ok"
    assert status.reconnects == 1 and cams[1].opens == 4  # first open, two refused reopens, the one that worked


def test_every_camera_failing_does_not_spin(files):
    a, b = files
    multi = MultiCapture([FaultySource(VideoFileSource(a, camera_id="a"), "fail", after=3, reopen_failures=99)],
                         threaded=True, timeout_s=0.05, retry_interval_s=0.05, max_retries=3)
    t0 = time.monotonic()
    sets, status = run(multi)
    assert status["a"].state == "lost"
    assert len(sets) < 10 and time.monotonic() - t0 >= 0.1  # waited for the retries instead of racing


def test_fault_wrapper_checks_its_arguments(files):
    src = VideoFileSource(files[0])
    with pytest.raises(ValueError, match="fault"):
        FaultySource(src, "explode", after=1)
    with pytest.raises(ValueError, match="after"):
        FaultySource(src, "fail", after=-1)
    with pytest.raises(ValueError, match="FrameSource"):
        FaultySource("a.avi", "fail", after=1)


def test_no_capture_thread_is_left_running(files):
    a, b = files
    before = {t for t in threading.enumerate()}
    with MultiCapture([VideoFileSource(a, camera_id="a"), VideoFileSource(b, camera_id="b")], threaded=True) as m:
        m.read()
    time.sleep(0.05)
    assert not [t for t in threading.enumerate() if t not in before and t.name.startswith("capture-")]
