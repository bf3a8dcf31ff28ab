"""The latency benchmark's parts: the file played like a live camera (on a simulated clock) and the paint hook."""

import math

import numpy as np
import pytest

from app.bench_latency import PacedFileCamera, painted_latencies, summary
from puppetcam.capture import VideoFileSource
from puppetcam.data import sample_session


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t

    def sleep(self, s):
        assert s > 0
        self.t += s


@pytest.fixture
def video():
    return sample_session("walk") / "cam0.avi"


def test_frames_come_at_the_files_rate_stamped_on_the_clock(video):
    clock = Clock()
    with VideoFileSource(video) as plain:
        first = [plain.read().image for _ in range(6)]
        fps, count = plain.properties.fps, plain.properties.frame_count
    cam = PacedFileCamera(video, clock=clock, sleep=clock.sleep).open()
    assert cam.properties.live and cam.properties.frame_count is None
    frames = [cam.read() for _ in range(3)]
    assert [f.index for f in frames] == [0, 1, 2]
    assert np.allclose([f.timestamp_s for f in frames], 100.0 + np.arange(3) / fps)
    assert all(np.array_equal(f.image, first[k]) for k, f in enumerate(frames))
    clock.t += 2.5 / fps  # the reader was busy: frames 3 and 4 went by, the next is 5
    late = cam.read()
    assert late.index == 5 and late.timestamp_s == pytest.approx(100.0 + 5 / fps)
    assert np.array_equal(late.image, first[5])
    cam.close()
    # a camera never ends: at the end of the file it plays again
    cam = PacedFileCamera(video, clock=clock, sleep=clock.sleep).open()
    for _ in range(count + 2):
        frame = cam.read()
    assert frame.index == count + 1 and np.array_equal(frame.image, first[1])
    cam.close()


def test_only_the_first_paint_of_a_picture_counts():
    class View:
        def __init__(self):
            self.captured_s = math.nan

        def paintEvent(self, event):
            pass

    clock = Clock()
    record = []
    undo = painted_latencies(View, record, clock=clock)
    try:
        v = View()
        v.paintEvent(None)  # nothing shown yet
        v.captured_s = 99.97
        v.paintEvent(None)
        clock.t += 0.5
        v.paintEvent(None)  # a repaint (a resize, the caption) of the same picture
        v.captured_s = 100.4
        v.paintEvent(None)
    finally:
        undo()
    assert np.allclose(record, [0.03, 0.1])
    s = summary(record, [0.02])
    assert s["latency_frames"] == 2 and s["latency_median_ms"] == pytest.approx(65.0)
    assert s["latency_to_fit_median_ms"] == pytest.approx(20.0)
    assert math.isnan(summary([])["latency_median_ms"])
