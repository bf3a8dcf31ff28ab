"""Screenshots of the app for the docs.

Run under a virtual screen:  xvfb-run -a .venv/bin/python scripts/screenshots.py [--out DIR]

Opens the app on the bundled sample session, captures a few keys as the puppet moves, and saves PNGs of the
main window to docs/screenshots/, one of the one-camera alternatives picture (a synthetic figure) and one of
Tools > Measure the puppet fed with the marker pixels of a synthetic random puppet in 12 held poses. The
live-view benchmark is ``puppetcam bench app`` (app/bench.py).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from PyQt6.QtWidgets import QApplication  # noqa: E402

from app.open_project import Document  # noqa: E402
from app.main_window import MainWindow  # noqa: E402
from puppetcam.pipeline.sources import SourceSpec  # noqa: E402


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

    from app.widgets.alternatives import AlternativesView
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


def measure_shot(app, out_dir, autosave_dir):
    """Tools > Measure the puppet after 12 held poses of a synthetic random puppet (off-centre markers, two
    cameras of unknown focal length) were taken: the estimates, their uncertainty and the advice."""
    import numpy as np

    from puppetcam.model import default_intrinsics, default_puppet
    from puppetcam.synth.selfcal import selfcal_session

    window = MainWindow(Document(autosave_dir=autosave_dir), confirm=lambda title, text: True,
                        inform=lambda title, text: print(f"{title}: {text}", file=sys.stderr), isolate=False)
    window.show()
    window.actions["measure_puppet"].trigger()
    dialog = window.measure_puppet
    session = selfcal_session(default_puppet(), np.random.default_rng(3), frame_sets=12, cameras=2)
    guesses = [default_intrinsics(c.width, c.height) for c in session.cameras]
    for pts in session.points:
        dialog.take(pts[0], guesses, ("cam0", "cam1"))
        wait_for(app, lambda: not dialog.estimating, timeout=60.0)
    dialog.resize(1200, 760)
    pump(app, 0.5)
    path = out_dir / "measure_puppet.png"
    dialog.grab().save(str(path))
    dialog.close()
    window.document.undo.setClean()
    window.close()
    return path


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=str(ROOT / "docs" / "screenshots"))
    args = parser.parse_args(argv)
    app = QApplication(sys.argv[:1])
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        for p in screenshots(app, Path(args.out), Path(tmp)):
            print(f"wrote {p}")
        print(f"wrote {alternatives_shot(app, Path(args.out))}")
        print(f"wrote {measure_shot(app, Path(args.out), Path(tmp))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
