"""replay(..., workers=N): the same result to the last bit as the sequential replay, and no thread left behind
whatever way the replay ends."""

import signal
import threading

import numpy as np
import pytest

from puppetcam import data
from puppetcam.bench import within_take
from puppetcam.bench.within_take import bits
from puppetcam.capture import MultiCapture
from puppetcam.markers import MarkerDetector
from puppetcam.pipeline import parallel, replay
from puppetcam.synth.scenarios import get_scenario, write_scenario_session

THREADS = ("replay-decode", "replay-detect")


def run(session, puppet, workers, **kw):
    """(report, the FrameFits seen by on_frame, the replay threads seen alive while it ran)."""
    fits, seen = [], set()

    def on_frame(fit, images, cameras):
        fits.append(fit)
        seen.update(t.name.rsplit("_", 1)[0] for t in threading.enumerate())

    return replay(session, puppet, keys="every", on_frame=on_frame, workers=workers, **kw), fits, seen


def same_replay(a, b):
    (ra, fa, _), (rb, fb, _) = a, b
    assert len(ra.rows) == len(rb.rows) and len(fa) == len(fb)
    for x, y in zip(ra.rows, rb.rows):
        assert bits(x) == bits(y), (x, y)
    for x, y in zip(fa, fb):  # every detected point and every number of every solve
        assert bits(x) == bits(y), x.index
    ka, kb = ra.timeline.keys, rb.timeline.keys
    assert len(ka) == len(kb)
    for x, y in zip(ka, kb):
        assert bits(x) == bits(y), x.time_s
    assert bits(ra.cameras) == bits(rb.cameras) and ra.warnings == rb.warnings


def replay_threads():
    return [t for t in threading.enumerate() if t.name.startswith(THREADS)]


@pytest.fixture(autouse=True)
def no_thread_left():
    assert not replay_threads()
    yield
    assert not replay_threads(), replay_threads()  # joined when replay returned or raised, no waiting


@pytest.fixture(scope="module")
def stress_session(tmp_path_factory, puppet):
    """Three small cameras, real motion at 5 fps then random poses, hands, rods, top light: the tracker's
    recovery paths (whole-image searches, cold solves raced against warm ones) run on many frames."""
    scenario = get_scenario("stress_mix", cameras=3, width=320, height=240)
    return write_scenario_session(tmp_path_factory.mktemp("stress") / "take", puppet, scenario, 14, seed=16)


@pytest.mark.parametrize("name", ["keyframes", "walk"])
def test_bundled_sessions_replay_identically_with_workers(puppet, name):
    session = data.sample_session(name)
    one = run(session, puppet, 1)
    assert one[2].isdisjoint(THREADS)  # workers=1 is the sequential replay: no thread of its own
    two = run(session, puppet, 2)
    assert set(THREADS) <= two[2]  # the decoding and a camera's detection ran on threads
    same_replay(one, two)
    same_replay(one, run(session, puppet, 3))


def test_a_stress_take_with_recoveries_replays_identically_with_workers(puppet, stress_session, monkeypatch):
    searches = {"whole": 0, "around": 0, "box": 0}
    detect = MarkerDetector.detect

    def counted(self, image, **kw):
        searches["box" if "search_box" in kw else "around" if "predicted_px" in kw else "whole"] += 1
        return detect(self, image, **kw)

    monkeypatch.setattr(MarkerDetector, "detect", counted)
    one = run(stress_session, puppet, 1)
    monkeypatch.undo()
    frames, cams = len(one[0].rows), len(one[0].cameras)
    # the recovery paths ran: whole images searched again, searches again around a moved fit and in the box
    # around the figure, cold solves, failed frames
    assert searches["whole"] >= cams + 10 and searches["around"] >= cams * (frames - 1) + 5, searches
    assert searches["box"] >= 1 and one[0].failed_frames >= 1 and any(f.recovered for f in one[1]), searches
    for workers in (2, 3):
        other = run(stress_session, puppet, workers)
        assert set(THREADS) <= other[2]
        same_replay(one, other)


@pytest.mark.parametrize("workers", [0, -1, 1.5, 2.0, "2", True])
def test_workers_must_be_a_whole_number_of_at_least_one(puppet, workers):
    with pytest.raises(ValueError, match="workers must be a whole number >= 1"):
        replay(data.sample_session("keyframes"), puppet, workers=workers)


def test_a_numpy_integer_is_a_whole_number():
    assert parallel.check_workers(np.int64(3)) == 3 and type(parallel.check_workers(np.int64(3))) is int


def test_the_default_follows_the_cores_and_the_cameras(monkeypatch):
    for cores, cameras, expected in [(1, 2, 1), (2, 2, 2), (8, 2, 2), (8, 3, 3), (2, 4, 2), (8, 1, 2), (1, 1, 1)]:
        monkeypatch.setattr(parallel, "cpu_count", lambda: cores)
        assert parallel.default_workers(cameras) == expected, (cores, cameras)
    monkeypatch.undo()
    assert parallel.cpu_count() >= 1


class Stop(Exception):
    pass


@pytest.mark.parametrize("workers", [1, 2, 3])
def test_a_consumer_that_raises_stops_every_thread(puppet, stress_session, workers):
    count = []

    def on_frame(fit, images, cameras):
        count.append(fit.index)
        if len(count) == 4:
            raise Stop

    with pytest.raises(Stop):
        replay(stress_session, puppet, on_frame=on_frame, workers=workers)
    assert count == [0, 1, 2, 3]


@pytest.mark.skipif(signal.getsignal(signal.SIGINT) is not signal.default_int_handler,
                    reason="SIGINT is not Python's KeyboardInterrupt here")
def test_ctrl_c_stops_every_thread(puppet):
    count = []

    class Bar:
        def update(self, n):
            count.append(n)
            if len(count) == 5:
                signal.raise_signal(signal.SIGINT)  # as a Ctrl-C lands: in the main thread, between two steps

    with pytest.raises(KeyboardInterrupt):
        replay(data.sample_session("walk"), puppet, progress=Bar(), workers=3)
    assert len(count) < 10


def test_a_decoding_error_reaches_the_caller_after_the_sets_before_it(puppet, monkeypatch):
    read = MultiCapture.read

    def failing(self):
        if self._set_index == 6:
            raise RuntimeError("the disk went away")
        return read(self)

    monkeypatch.setattr(MultiCapture, "read", failing)
    for workers in (1, 2):
        seen = []
        with pytest.raises(RuntimeError, match="the disk went away"):
            replay(data.sample_session("keyframes"), puppet, workers=workers,
                   on_frame=lambda fit, images, cameras: seen.append(fit.index))
        assert seen == list(range(6)), workers


def test_a_detection_error_on_a_pool_thread_reaches_the_caller(puppet, monkeypatch):
    detect = MarkerDetector.detect
    calls = []

    def failing(self, image, **kw):
        calls.append(threading.current_thread().name)
        if len(calls) == 20:
            raise RuntimeError("detector broke")
        return detect(self, image, **kw)

    monkeypatch.setattr(MarkerDetector, "detect", failing)
    with pytest.raises(RuntimeError, match="detector broke"):
        replay(data.sample_session("keyframes"), puppet, workers=2)
    assert any(name.startswith("replay-detect") for name in calls)


def test_prefetch_is_in_order_and_stops_when_the_consumer_leaves_early():
    produced = []

    def endless():
        n = 0
        while True:
            produced.append(n)
            yield n
            n += 1

    with parallel.Prefetch(endless(), depth=2) as items:
        got = []
        for item in items:
            got.append(item)
            if len(got) == 50:
                break
    assert got == list(range(50))
    assert not replay_threads()
    assert len(produced) <= 50 + 2 + 1  # read ahead by the queue's depth and the one in hand, no more
    with parallel.Prefetch(iter(range(7))) as items:
        assert list(items) == list(range(7))


def test_the_cli_takes_workers(tmp_path, capsys):
    from puppetcam.cli import main

    assert main(["replay", str(data.sample_session("keyframes")), "--out", str(tmp_path / "a"), "--quiet",
                 "--workers", "2"]) == 0
    assert main(["replay", str(data.sample_session("keyframes")), "--out", str(tmp_path / "b"), "--quiet",
                 "--workers", "0"]) == 2
    assert "--workers must be a whole number >= 1" in capsys.readouterr().err


def test_the_within_take_benchmark_reports_rates_ratios_and_identity(puppet):
    report = within_take.run(puppet, data.sample_session("keyframes"), workers_list=(1, 2), rounds=1)
    assert report["identical"] and report["differences"] == []
    assert set(report["workers"]) == {"1", "2"} and report["config"]["frames"] == 90
    assert report["workers"]["1"]["ratio"] == 1.0
    assert all(row["median_frame_sets_per_s"] > 0 for row in report["workers"].values())
    table = within_take.format_table(report)
    assert "identical results: yes" in table and len(table.splitlines()) == 6
    with pytest.raises(ValueError, match="workers_list entry"):
        within_take.run(puppet, data.sample_session("keyframes"), workers_list=(1, 0))
