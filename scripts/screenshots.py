"""Screenshots of the app for the docs, and the live-view benchmark.

Run under a virtual screen:  xvfb-run -a .venv/bin/python scripts/screenshots.py [--bench SECONDS]

- opens the app on the bundled sample session, captures a few keys as the puppet moves, and saves PNGs of the
  main window to docs/screenshots/, and one of the one-camera alternatives picture (a synthetic figure);
- with --bench: plays two file-backed cameras (the 'walk' sample's 640x480 videos, each with its calibration)
  live at their real rate with detection and solving on, and reports the camera views' refresh rate and the
  longest stretch the GUI thread was busy: the longest GUI-thread handler of a frame or paint, and a 5 ms
  QTimer heartbeat's longest gap between ticks, live and (for comparison) with the app idle.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from PyQt6.QtCore import Qt, QTimer  # noqa: E402
from PyQt6.QtWidgets import QApplication  # noqa: E402

from app.document import Document  # noqa: E402
from app.main_window import MainWindow  # noqa: E402
from app.sources import SourceSpec  # noqa: E402
from puppetcam.cli.demo import SAMPLES_DIR  # noqa: E402


def pump(app, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        app.processEvents()
        time.sleep(0.002)


def wait_for(app, predicate, timeout=20.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        app.processEvents()
        if predicate():
            return True
        time.sleep(0.005)
    raise TimeoutError("the app did not get there in time")


def window_on(spec, autosave_dir, *, isolate=True):
    window = MainWindow(Document(autosave_dir=autosave_dir), confirm=lambda title, text: True,
                        inform=lambda title, text: print(f"{title}: {text}", file=sys.stderr), isolate=isolate)
    window.resize(1600, 1000)
    window.show()
    window.start_capture(spec)
    return window


def screenshots(app, out_dir, autosave_dir):
    out_dir.mkdir(parents=True, exist_ok=True)
    window = window_on(SourceSpec.sample("keyframes"), autosave_dir)
    wait_for(app, lambda: window.packet is not None and not window.packet.fit.failed)
    window.step_box.setValue(0.5)
    for _ in range(5):
        pump(app, 0.45)  # let the puppet move between keys
        wait_for(app, lambda: not window.packet.fit.failed)
        window.capture_key()
    window.timeline.set_playhead(1.25)
    window.view3d.yaw, window.view3d.pitch = 0.7, 0.3
    pump(app, 0.5)
    paths = [out_dir / "main_window.png"]
    window.grab().save(str(paths[0]))
    window.timeline.select([1.0])
    window.camera_views["cam0"].zoom = 2.0
    pump(app, 0.3)
    paths.append(out_dir / "main_window_zoomed.png")
    window.grab().save(str(paths[1]))
    window.stop_capture()
    window.document.undo.setClean()
    window.close()
    return paths


def alternatives_shot(app, out_dir):
    """The status panel's one-camera alternatives: a posed synthetic figure (left forearm bent toward the camera,
    right arm raised away from it) seen by one camera, solved, its hypotheses side by side, the second picked."""
    import numpy as np

    from app.alternatives import AlternativesView
    from puppetcam.model import default_puppet
    from puppetcam.model.kinematics import pose_from_angles
    from puppetcam.solve import solve
    from puppetcam.synth.problems import look_at, pinhole, project_points

    puppet = default_puppet()
    angles = np.zeros(puppet.n_internal)
    angles[3], angles[5], angles[15] = 1.2, -0.9, 1.0  # l_elbow, r_shoulder, r_knee
    h = puppet.height_m
    view, cam = look_at([0.25 * h, 0.3 * h, 4 * h], [0.0, 0.0, 0.0]), pinhole()
    px = project_points(puppet, pose_from_angles(puppet, angles), [view], [cam])
    result = solve(puppet, px + np.random.default_rng(1).normal(0.0, 0.3, px.shape), [cam])
    widget = AlternativesView(puppet)
    widget.resize(440, 100)
    widget.set_hypotheses(result.hypotheses)
    widget.pick(1)
    widget.show()
    pump(app, 0.3)
    path = out_dir / "alternatives.png"
    widget.grab().save(str(path))
    widget.close()
    return path


def run_for(app, seconds):
    """Run the real event loop for ``seconds``."""
    QTimer.singleShot(int(seconds * 1000), lambda: app.exit(0))  # quit() would close the windows
    app.exec()


def heartbeat(app, seconds, on_beat=None):
    """Gaps (s) between the ticks of a 5 ms precise timer while the event loop runs for ``seconds``: a gap
    longer than 5 ms is time the GUI thread could not serve its events (busy, or not scheduled)."""
    gaps = []
    last = [time.perf_counter()]

    def beat():
        now = time.perf_counter()
        gaps.append(now - last[0])
        last[0] = now
        if on_beat is not None:
            on_beat(now)

    timer = QTimer()
    timer.setTimerType(Qt.TimerType.PreciseTimer)
    timer.setInterval(5)
    timer.timeout.connect(beat)
    last[0] = time.perf_counter()
    timer.start()
    run_for(app, seconds)
    timer.stop()
    return sorted(gaps[1:])


def timed(cls, name, record):
    """Wrap method ``name`` of ``cls`` to record how long each call takes (seconds)."""
    original = getattr(cls, name)

    def wrapper(self, *args, **kwargs):
        t = time.perf_counter()
        try:
            return original(self, *args, **kwargs)
        finally:
            record.append(time.perf_counter() - t)
    setattr(cls, name, wrapper)


def bench(app, seconds, autosave_dir, *, isolate=True):
    from app.camera_view import CameraView
    from app.view3d import View3D
    walk = SAMPLES_DIR / "walk"
    spec = SourceSpec(paths=(str(walk / "cam0.avi"), str(walk / "cam1.avi")),
                      calibrations=(str(walk / "cam0.calib.yaml"), str(walk / "cam1.calib.yaml")))
    idle = heartbeat(app, min(seconds, 5.0))  # this machine's own scheduling jitter, nothing else running
    handlers = []  # every GUI-thread handler of a new frame, and every paint of a camera or 3D view
    timed(MainWindow, "_on_frame", handlers)
    timed(CameraView, "paintEvent", handlers)
    timed(View3D, "paintEvent", handlers)
    window = window_on(spec, autosave_dir, isolate=isolate)
    wait_for(app, lambda: window.packet is not None)
    run_for(app, 1.0)  # warm up (first solves)
    handlers.clear()
    shown = []
    seen = [None]

    def on_beat(now):
        p = window.packet
        if p is not None and (p.index, p.loops) != seen[0]:
            seen[0] = (p.index, p.loops)
            shown.append(now)

    paints0 = window.camera_views["cam0"].paints
    frames0 = window.worker.frames_done
    t0 = time.perf_counter()
    live = heartbeat(app, seconds, on_beat)
    elapsed = time.perf_counter() - t0

    def p99(g):
        return 1000 * g[int(0.99 * (len(g) - 1))]
    result = {
        "seconds": elapsed,
        "camera_frames_shown_per_s": len(shown) / elapsed,
        "cam0_paints_per_s": (window.camera_views["cam0"].paints - paints0) / elapsed,
        "worker_frames_per_s": (window.worker.frames_done - frames0) / elapsed,
        "gui_handler_longest_ms": 1000 * max(handlers),
        "gui_handler_mean_ms": 1000 * sum(handlers) / len(handlers),
        "heartbeat_live_longest_gap_ms": 1000 * live[-1],
        "heartbeat_live_p99_gap_ms": p99(live),
        "heartbeat_idle_longest_gap_ms": 1000 * idle[-1],
        "heartbeat_idle_p99_gap_ms": p99(idle),
    }
    window.stop_capture()
    window.close()
    return result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=str(ROOT / "docs" / "screenshots"))
    parser.add_argument("--bench", type=float, default=0.0, metavar="SECONDS", help="also run the benchmark")
    parser.add_argument("--no-shots", action="store_true", help="only the benchmark")
    parser.add_argument("--thread", action="store_true",
                        help="benchmark with the solver in a thread of the app's process instead of its own process")
    args = parser.parse_args(argv)
    app = QApplication(sys.argv[:1])
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        if not args.no_shots:
            for p in screenshots(app, Path(args.out), Path(tmp)):
                print(f"wrote {p}")
            print(f"wrote {alternatives_shot(app, Path(args.out))}")
        if args.bench > 0:
            for k, v in bench(app, args.bench, Path(tmp), isolate=not args.thread).items():
                print(f"{k:24s} {v:.2f}" if isinstance(v, float) else f"{k:24s} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
