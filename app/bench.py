"""``puppetcam bench app``: the live camera views' refresh rate and how long the GUI thread is busy at a stretch.

Plays two file-backed cameras (the 'walk' sample's 640x480 videos with their calibrations) at their real rate
(30 fps) with detection and solving on, in a 1600x1000 main window, and measures on the GUI thread:

- **busy stretches**: every event the GUI thread handles (input, paints, timers, the worker's queued frame
  signals) is timed in ``QApplication.notify``; events handled back to back (under 0.5 ms apart, so the thread
  could not have served input in between) join into one stretch. The longest stretch is "the longest the GUI
  thread was busy" by the wall clock. On a shared 2-core machine part of a stretch can be the thread sitting
  ready to run while the cores serve the capture thread, the solver process and the X server: Linux reports
  that run-queue wait per thread (``/proc/thread-self/schedstat``), so each stretch is also given without it
  ("the app's": working, or waiting on its own calls such as the X server's replies), which is what the
  50 ms target is judged on; both are printed. The same is measured first with the app idle but for a 5 ms
  timer that does nothing, for comparison.
- each frame handler and camera/3D-view paint (wall time of the Python call);
- the frames shown per second (new frame-sets reaching the camera views).
- **latency** (a second run, ``--latency-seconds``): the same videos delivered like live cameras
  (:mod:`app.bench_latency`), and per picture the time from its frame's capture timestamp to the end of its first
  paint in its camera view: median and p95, judged against 50 ms (on top of the camera's own delay).

Run it under a real or virtual X server (``xvfb-run -a puppetcam bench app``); without a display it uses Qt's
offscreen platform, which paints the same widgets but composes no screen.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from puppetcam.cli.bench import show_report

# the views cannot show more frames than the 30 fps sources give: that rate is met when the count over the run
# is within 0.5 % of it (a frame or two lost at the start and end of the measuring window)
TARGETS = {"camera_frames_shown_per_s": (">=", 29.85, "30 (the sources' rate, within 0.5 %)"),
           "gui_busy_own_longest_ms": ("<=", 50.0, "50"),
           "latency_median_ms": ("<=", 50.0, "50 on top of the camera's delay"),
           "latency_p95_ms": ("<=", 50.0, "50 on top of the camera's delay")}


def timed_application_class():
    """A QApplication subclass that times every event the GUI thread handles (its ``notify``), the way to see all
    of its work: input, paints, timers and the queued signals from the capture worker all arrive as events."""
    import threading

    from PyQt6.QtWidgets import QApplication

    class TimedApplication(QApplication):
        def __init__(self, argv):
            super().__init__(argv)
            self.meter = None
            self._depth = 0
            self._gui_thread = threading.get_ident()

        def notify(self, receiver, event):
            meter = self.meter
            if meter is None or self._depth or threading.get_ident() != self._gui_thread:
                return super().notify(receiver, event)
            self._depth += 1
            t, c, q = time.perf_counter(), time.thread_time(), meter.queued_s()
            try:
                return super().notify(receiver, event)
            finally:
                self._depth -= 1
                meter.add(t, time.perf_counter(), meter.queued_s() - q, receiver, event, time.thread_time() - c)

    return TimedApplication


class BusyMeter:
    """Top-level event handling times on the GUI thread, and busy stretches: events handled back to back
    (less than ``join_s`` apart, so the thread never got to wait for input in between) count as one stretch.

    Linux tells how long a thread sat ready to run while the machine gave its core to someone else
    (/proc/thread-self/schedstat, the run-queue wait); each stretch keeps that part too, so a stretch can be
    split into the app's time (working, or waiting on its own calls) and the machine's. Make it on the GUI thread.
    """

    def __init__(self, join_s=0.0005):
        self.join_s = join_s
        self.events = []
        self.stretches = []  # wall seconds
        self.stretches_queued = []  # of which the thread was runnable but not running
        self.slowest = []  # (seconds, what): the longest events, to see what took the time
        self._start = self._end = None
        self._queued = 0.0
        try:
            self._fd = os.open("/proc/thread-self/schedstat", os.O_RDONLY)
        except OSError:
            self._fd = None

    def queued_s(self):
        """This thread's total run-queue wait so far, seconds (0 where the system does not tell)."""
        if self._fd is None:
            return 0.0
        return int(os.pread(self._fd, 64, 0).split()[1]) * 1e-9

    def add(self, t0, t1, queued_s=0.0, receiver=None, event=None, cpu_s=math.nan):
        self.events.append(t1 - t0)
        if t1 - t0 > 0.02 and len(self.slowest) < 200:
            what = f"{type(receiver).__name__} {event.type().name}" if event is not None else ""
            self.slowest.append((t1 - t0, queued_s, cpu_s, what))
        if self._end is not None and t0 - self._end <= self.join_s:
            self._end = t1
            self._queued += queued_s
            return
        self.close()
        self._start, self._end, self._queued = t0, t1, queued_s

    def close(self):
        if self._start is not None:
            self.stretches.append(self._end - self._start)
            self.stretches_queued.append(self._queued)
        self._start = self._end = None
        self._queued = 0.0

    def release(self):
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def _metered(app, seconds, meter):
    app.meter = meter
    try:
        _run_for(app, seconds)
    finally:
        app.meter = None
        meter.close()
        meter.release()
    return meter


def _timed(cls, name, record):
    """Wrap method ``name`` of ``cls`` so each call's wall time (s) goes to ``record``; returns the undo."""
    original = getattr(cls, name)

    def wrapper(self, *args, **kwargs):
        t = time.perf_counter()
        try:
            return original(self, *args, **kwargs)
        finally:
            record.append(time.perf_counter() - t)
    setattr(cls, name, wrapper)
    return lambda: setattr(cls, name, original)


def _run_for(app, seconds):
    from PyQt6.QtCore import QTimer
    QTimer.singleShot(int(seconds * 1000), lambda: app.exit(0))  # quit() would close the windows
    app.exec()


def _wait_for(app, predicate, timeout_s=60.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        app.processEvents()
        if predicate():
            return
        time.sleep(0.005)
    raise TimeoutError("the app showed no fitted frame in time")


def _ms(values, q=None):
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return math.nan
    return 1000.0 * (float(a.max()) if q is None else float(np.quantile(a, q)))


def _latency(app, walk, seconds, isolate, window_for):
    """The latency run: a new window on the paced cameras, warmed up, then ``seconds`` of paints recorded."""
    from . import bench_latency
    from .widgets.camera_view import CameraView

    from .threads.capture_worker import CaptureWorker

    record, worker = [], []
    undo = [bench_latency.painted_latencies(CameraView, record),
            bench_latency.published_latencies(CaptureWorker, worker)]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            window = window_for(Path(tmp))
            window.start_capture(opener=bench_latency.paced_opener(walk))
            _wait_for(app, lambda: window.packet is not None and not window.packet.fit.failed)
            _run_for(app, 1.0)
            record.clear()
            worker.clear()
            t0 = time.perf_counter()
            _run_for(app, seconds)
            elapsed = time.perf_counter() - t0
            shown, solved = len(record), len(worker)
            window.stop_capture()
            window.close()
    finally:
        for u in undo:
            u()
    return {**bench_latency.summary(record, worker), "latency_seconds": elapsed,
            "latency_pictures_painted_per_s": shown / elapsed, "latency_sets_solved_per_s": solved / elapsed}


def run(seconds=15.0, *, isolate=True, idle_seconds=5.0, session=None, latency_seconds=10.0):
    """The report (a dict) of one benchmark run. isolate : solver in its own process (the app's default);
    latency_seconds : how long the latency run records (0: none)."""
    from PyQt6.QtWidgets import QApplication

    from puppetcam.data import sample_session

    from .widgets.camera_view import CameraView
    from .open_project import Document
    from .main import calm_garbage_collector
    from .main_window import MainWindow
    from puppetcam.pipeline.sources import SourceSpec
    from .widgets.view3d import View3D

    app = QApplication.instance() or timed_application_class()(sys.argv[:1])
    if not hasattr(app, "meter"):
        raise RuntimeError("the benchmark needs its own QApplication (run it as `puppetcam bench app`)")
    walk = Path(session) if session else sample_session("walk")
    spec = SourceSpec(paths=(str(walk / "cam0.avi"), str(walk / "cam1.avi")),
                      calibrations=(str(walk / "cam0.calib.yaml"), str(walk / "cam1.calib.yaml")))
    from PyQt6.QtCore import Qt, QTimer
    tick = QTimer()
    tick.setTimerType(Qt.TimerType.PreciseTimer)
    tick.setInterval(5)
    tick.timeout.connect(lambda: None)
    tick.start()
    idle = _metered(app, idle_seconds, BusyMeter())
    tick.stop()
    handlers = []
    undo = [_timed(MainWindow, "_on_frame", handlers), _timed(CameraView, "paintEvent", handlers),
            _timed(View3D, "paintEvent", handlers)]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            window = MainWindow(Document(autosave_dir=Path(tmp)), confirm=lambda title, text: True,
                                inform=lambda title, text: print(f"{title}: {text}", file=sys.stderr),
                                isolate=isolate)
            window.resize(1600, 1000)
            window.show()
            window.start_capture(spec)
            calm_garbage_collector()  # as the app does at start
            _wait_for(app, lambda: window.packet is not None and not window.packet.fit.failed)
            _run_for(app, 1.0)  # warm up: the first solves, the rig being estimated
            handlers.clear()
            seen, shown = [None], [0]

            def count_new(_packet):
                p = window.packet
                if (p.index, p.loops) != seen[0]:
                    seen[0] = (p.index, p.loops)
                    shown[0] += 1
            window.packet_shown.connect(count_new)
            frames0 = window.worker.frames_done
            t0 = time.perf_counter()
            live = _metered(app, seconds, BusyMeter())
            elapsed = time.perf_counter() - t0
            worker_fps = (window.worker.frames_done - frames0) / elapsed
            failed = window.packet.fit.failed
            window.stop_capture()
            window.close()
    finally:
        for u in undo:
            u()

    def window_for(folder):
        w = MainWindow(Document(autosave_dir=folder), confirm=lambda title, text: True,
                       inform=lambda title, text: print(f"{title}: {text}", file=sys.stderr), isolate=isolate)
        w.resize(1600, 1000)
        w.show()
        calm_garbage_collector()
        return w
    latency = (_latency(app, walk, latency_seconds, isolate, window_for) if latency_seconds > 0
               else {**_no_latency(), "latency_seconds": 0.0, "latency_pictures_painted_per_s": math.nan,
                     "latency_sets_solved_per_s": math.nan})
    platform = app.platformName()
    return {
        "config": {"seconds": elapsed, "solver": "process" if isolate else "worker thread", "platform": platform,
                   "session": str(walk), "cameras": 2, "size": [640, 480], "source_fps": 30},
        "camera_frames_shown_per_s": shown[0] / elapsed,
        "worker_frames_per_s": worker_fps,
        "gui_busy_longest_ms": _ms(live.stretches),
        "gui_busy_own_longest_ms": _ms(np.subtract(live.stretches, live.stretches_queued)),
        "gui_busy_own_p99_ms": _ms(np.subtract(live.stretches, live.stretches_queued), 0.99),
        "gui_queued_longest_ms": _ms(live.stretches_queued),
        "schedstat": os.path.exists("/proc/thread-self/schedstat"),
        "gui_busy_p99_ms": _ms(live.stretches, 0.99),
        "gui_busy_median_ms": _ms(live.stretches, 0.5),
        "gui_busy_stretches": len(live.stretches),
        "gui_busy_over_50ms": int(np.sum(np.asarray(live.stretches) > 0.05)),
        "idle_busy_over_50ms": int(np.sum(np.asarray(idle.stretches) > 0.05)),
        "gui_busy_fraction": float(sum(live.stretches) / elapsed),
        "gui_event_longest_ms": _ms(live.events),
        "gui_events": len(live.events),
        # the longest events: wall time, of which waiting for a core, and the thread's own CPU time in them
        "slowest_events": [{"ms": 1000 * d, "queued_ms": 1000 * q, "cpu_ms": 1000 * c, "event": what}
                           for d, q, c, what in sorted(live.slowest, reverse=True)[:10]],
        "idle_busy_longest_ms": _ms(idle.stretches),
        "idle_busy_p99_ms": _ms(idle.stretches, 0.99),
        "gui_handler_longest_ms": _ms(handlers),
        "gui_handler_p99_ms": _ms(handlers, 0.99),
        "gui_handler_mean_ms": 1000.0 * float(np.mean(handlers)) if handlers else math.nan,
        "last_fit_failed": bool(failed),
        **latency,
    }


def _no_latency():
    from .bench_latency import summary
    return summary([])


def format_table(report):
    c = report["config"]
    rows = [
        ("setup", f"{c['cameras']} file-backed cameras {c['size'][0]}x{c['size'][1]} at {c['source_fps']} fps, "
                  f"solver in a {c['solver']}, Qt platform {c['platform']}, {c['seconds']:.1f} s"),
    ]
    for key, label in (("camera_frames_shown_per_s", "frames shown /s"), ("worker_frames_per_s", "frames solved /s"),
                       ("gui_busy_longest_ms", "GUI busy longest ms"),
                       ("gui_busy_own_longest_ms", "app's busy longest ms"),
                       ("gui_queued_longest_ms", "core wait longest ms"),
                       ("gui_busy_own_p99_ms", "app's busy p99 ms"), ("gui_busy_p99_ms", "GUI busy p99 ms"),
                       ("gui_busy_median_ms", "GUI busy median ms"), ("gui_busy_fraction", "GUI busy fraction"),
                       ("gui_event_longest_ms", "longest event ms"),
                       ("idle_busy_longest_ms", "idle: busy longest ms"), ("idle_busy_p99_ms", "idle: busy p99 ms"),
                       ("gui_handler_longest_ms", "handler longest ms"), ("gui_handler_p99_ms", "handler p99 ms"),
                       ("gui_handler_mean_ms", "handler mean ms"),
                       ("latency_median_ms", "latency median ms"), ("latency_p95_ms", "latency p95 ms"),
                       ("latency_max_ms", "latency max ms"),
                       ("latency_to_fit_median_ms", "  to fit ready median"),
                       ("latency_to_fit_p95_ms", "  to fit ready p95")):
        value = report[key]
        target = TARGETS.get(key)
        verdict = ""
        if target is not None:
            ok = value >= target[1] if target[0] == ">=" else value <= target[1]
            verdict = f"   target {target[0]} {target[2]}: {'met' if ok else 'NOT met'}"
        rows.append((label, f"{value:.3f}{verdict}" if key == "gui_busy_fraction" else f"{value:.1f}{verdict}"))
    rows.append(("stretches over 50 ms", f"{report['gui_busy_over_50ms']} of {report['gui_busy_stretches']} "
                                         f"(idle: {report['idle_busy_over_50ms']})"))
    rows.append(("latency run", f"{report['latency_frames']} pictures painted in {report['latency_seconds']:.1f} s "
                                f"from 2 paced file cameras (capture stamp to the end of the paint), "
                                f"{report['latency_sets_solved_per_s']:.1f} sets solved /s"))
    return "\n".join(f"{k:<24}{v}" for k, v in rows)



def register(kinds):
    """Add ``puppetcam bench app`` (through the ``puppetcam.bench`` entry point)."""
    import argparse
    p = kinds.add_parser(
        "app", help="the desktop app live: camera views' refresh rate, how long the GUI thread is busy, latency",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Opens the app's main window on the 'walk' sample's two 640x480 videos playing at 30 fps "
                    "with detection and solving on, and measures the frames shown per second and the GUI "
                    "thread's busy stretches (every event timed in QApplication.notify, with the wait for a core "
                    "taken out), also with the app idle for comparison; then, with the videos delivered like live "
                    "cameras, the latency from each frame's capture timestamp to its fit painted (median, p95). "
                    "Run it under an X server "
                    "(xvfb-run -a puppetcam bench app); without one it uses Qt's offscreen platform. See "
                    "app/bench.py.")
    p.add_argument("--json", metavar="FILE", help="write the report as JSON here")
    p.add_argument("--seconds", type=float, default=15.0, help="how long the cameras play while measuring")
    p.add_argument("--idle-seconds", type=float, default=5.0, help="how long the idle baseline is measured first")
    p.add_argument("--latency-seconds", type=float, default=10.0,
                   help="how long the latency run (the videos paced like live cameras) records; 0 skips it")
    p.add_argument("--thread", action="store_true",
                   help="solve in the capture worker's thread instead of the solver process (the app's default)")
    p.set_defaults(func=main)


def main(args):
    """``puppetcam bench app`` (args: seconds, idle_seconds, thread, json)."""
    if args.seconds <= 0 or args.idle_seconds <= 0:
        raise ValueError(f"--seconds and --idle-seconds must be positive, got {args.seconds}, {args.idle_seconds}")
    if not args.latency_seconds >= 0:
        raise ValueError(f"--latency-seconds must be 0 or more, got {args.latency_seconds}")
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    report = run(args.seconds, isolate=not args.thread, idle_seconds=args.idle_seconds,
                 latency_seconds=args.latency_seconds)
    return show_report(sys.modules[__name__], report, args.json)
