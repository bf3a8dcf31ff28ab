"""The app started from parsed command-line arguments (app/cli.py parses them): the sources they ask for,
the main window, the Qt event loop."""

from __future__ import annotations

import gc
import sys
from pathlib import Path

def source_spec(args):
    """The SourceSpec the arguments ask for, or None."""
    from puppetcam.pipeline.sources import SourceSpec
    if args.camera and args.video:
        raise ValueError("give --camera or --video, not both")
    size, rate = getattr(args, "size", None), getattr(args, "camera_fps", None)
    if (size or rate) and not args.camera:
        raise ValueError("--size and --camera-fps apply to live cameras: give them with --camera")
    if args.camera:
        devices = tuple(int(c) if str(c).isdigit() else c for c in args.camera)
        if size is None and rate is None:
            return SourceSpec(devices=devices)
        from puppetcam.capture import DeviceMode
        width, height = size or (None, None)
        return SourceSpec(devices=devices, modes=(DeviceMode(width, height, rate),))
    if args.video:
        return SourceSpec(paths=tuple(args.video), calibrations=tuple(args.calibration))
    return None


def make_window(args):
    """The main window for parsed arguments (the QApplication must exist)."""
    from .open_project import Document
    from .main_window import MainWindow
    from puppetcam.pipeline.sources import SourceSpec
    from .dialogs.sources_dialog import start_sources

    spec = source_spec(args)
    sample = None
    if spec is None and not args.project and args.sample.lower() != "none":
        # a wrong --sample stops here, before any window, naming the bundled recordings
        sample = SourceSpec.sample(args.sample)
    autosave_dir = Path(args.autosave_dir) if args.autosave_dir else Path.home() / ".local/share/puppetcam"
    doc = Document(autosave_dir=autosave_dir)
    settings = None
    if not getattr(args, "no_layout", False):
        from PyQt6.QtCore import QSettings
        settings = QSettings("puppetcam", "puppetcam")  # the platform's place (~/.config/puppetcam on Linux)
    window = MainWindow(doc, fps=args.fps, settings=settings, stream=start_stream(args, doc.project.puppet))
    if args.project:
        window.open_project(args.project)
    elif doc.recovery_available(None) and window.confirm(
            "Recover", "An untitled project was autosaved and not saved (the app may have crashed). Recover it?"):
        doc.recover(None)
    if spec is None and window.worker is None and args.sample.lower() != "none":
        spec = sample or SourceSpec.sample(args.sample)
    if spec is not None:
        start_sources(window, spec)  # live cameras that do not open are reported by name
    return window


def start_stream(args, puppet):
    """The started Publisher of ``--stream`` (None without it); a port in use is an OSError saying so."""
    if not getattr(args, "stream", None):
        return None
    from puppetcam.stream import Publisher, parse_address
    host, port = parse_address(args.stream)
    return Publisher(puppet, host=host, port=port, source="puppetcam app").start()


def calm_garbage_collector():
    """Move everything alive now (Qt bindings, numpy, the puppet, the window) out of the garbage collector's way:
    a full collection then only scans what was made since, instead of pausing the GUI thread for tens of
    milliseconds (36 ms was measured in the middle of a paint) each time it runs."""
    gc.collect()
    gc.freeze()


def run(args):
    from PyQt6.QtWidgets import QApplication
    app = QApplication.instance() or QApplication(sys.argv[:1])
    app.setApplicationName("puppetcam")
    window = make_window(args)
    window.show()
    calm_garbage_collector()
    return app.exec()
