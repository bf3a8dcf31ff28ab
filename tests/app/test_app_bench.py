"""`puppetcam bench app` runs the app live and reports what it measured (not a timing test: it checks the
benchmark works and its figures are sane, whatever this machine's speed)."""

import json
import math
import os
import subprocess
import sys


def test_the_app_benchmark_measures_a_live_window(tmp_path):
    out_json = tmp_path / "app.json"
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    out = subprocess.run([sys.executable, "-m", "puppetcam", "bench", "app", "--seconds", "2", "--idle-seconds",
                          "0.5", "--latency-seconds", "2", "--thread", "--json", str(out_json)], capture_output=True, text=True, timeout=240,
                         env=env)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "frames shown /s" in out.stdout and "GUI busy longest ms" in out.stdout
    report = json.loads(out_json.read_text())
    assert report["config"]["platform"] == "offscreen" and report["config"]["solver"] == "worker thread"
    assert report["camera_frames_shown_per_s"] > 1.0  # frames reached the views while measuring
    assert report["gui_events"] > 50 and report["gui_busy_stretches"] > 10
    busy = report["gui_busy_longest_ms"]
    assert math.isfinite(busy) and report["gui_busy_median_ms"] <= report["gui_busy_p99_ms"] <= busy
    assert report["gui_event_longest_ms"] <= busy + 1e-6  # a stretch holds at least its longest event
    assert 0.0 < report["gui_busy_fraction"] < 1.0
    # the latency run: pictures of the paced cameras painted, each at least as old as its fit took
    assert "latency median ms" in out.stdout and report["latency_frames"] > 5
    assert 0.0 < report["latency_median_ms"] <= report["latency_p95_ms"] <= report["latency_max_ms"] < 10_000
    assert 0.0 < report["latency_to_fit_median_ms"] <= report["latency_to_fit_p95_ms"]
    assert report["latency_to_fit_median_ms"] <= report["latency_max_ms"]


def test_the_app_benchmark_refuses_bad_options():
    out = subprocess.run([sys.executable, "-m", "puppetcam", "bench", "app", "--seconds", "0"], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode != 0 and "--seconds" in out.stderr
