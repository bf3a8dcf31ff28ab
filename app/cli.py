"""The app's command line: the options ``puppetcam app`` and ``puppetcam-app`` share, the check that a window
can open at all, and the ``app`` subcommand the app adds to ``puppetcam`` (an entry point in the
``puppetcam.commands`` group, so the core command line finds the app without importing it). Qt is imported only
when the app runs, never at import."""

from __future__ import annotations

import argparse
import math
import os
import sys


def _size(text):
    from puppetcam.capture.device import parse_size
    try:
        return parse_size(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _rate(text):
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"the camera frame rate must be a positive number such as 30, got {text!r}")
    return value


def add_mode_arguments(parser):
    """--size WxH and --camera-fps F: the mode asked of every --camera (``puppetcam app`` and ``puppetcam-app``)."""
    parser.add_argument("--size", type=_size, default=None, metavar="WxH",
                        help="resolution asked of the --camera devices, such as 1280x720 (default: the driver's)")
    parser.add_argument("--camera-fps", type=_rate, default=None, metavar="F",
                        help="frame rate asked of the --camera devices (default: the driver's)")


def _fps(text):
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 0 < value <= 1000:
        raise argparse.ArgumentTypeError(f"the project frame rate must be a number in (0, 1000], got {text!r}")
    return value


def add_arguments(parser):
    """The app's options, shared by ``puppetcam app`` and ``puppetcam-app`` (one definition for both)."""
    parser.add_argument("--project", metavar="FILE", help="open this project file")
    parser.add_argument("--camera", action="append", default=[], metavar="N",
                        help="a live camera (index or device path); repeat for more cameras")
    add_mode_arguments(parser)
    parser.add_argument("--video", action="append", default=[], metavar="FILE",
                        help="a video file (one per camera), or a recorded session folder; repeatable")
    parser.add_argument("--calibration", action="append", default=[], metavar="YAML",
                        help="intrinsics YAML per --video, in order")
    parser.add_argument("--sample", default="keyframes",
                        help="bundled sample session opened when no camera, video or project is given "
                             "(default: keyframes; 'none' for no source)")
    parser.add_argument("--fps", type=_fps, default=None,
                        help="frame rate of a new project for playback, snapping and export (default 30; an "
                             "opened project keeps its own; Play > Frame rate changes it)")
    parser.add_argument("--autosave-dir", default=None,
                        help="where an untitled project autosaves (default: ~/.local/share/puppetcam)")
    parser.add_argument("--stream", metavar="[HOST:]PORT", default=None,
                        help="stream every solved frame and key live (docs/stream.md), e.g. to the Blender add-on "
                             "('puppetcam blender-addon'); 9350 is the add-on's default")
    parser.add_argument("--no-layout", action="store_true",
                        help="start with the default window layout and do not save it (the layout is kept "
                             "between runs otherwise)")
    return parser


def build_parser(parser=None):
    """The ``puppetcam-app`` parser (or ``parser`` given the app's options)."""
    parser = parser or argparse.ArgumentParser(prog="puppetcam-app",
                                               description="The puppetcam keyframing studio (PyQt6).")
    return add_arguments(parser)


def main(argv=None):
    """``puppetcam-app``."""
    import logging
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        return run(args)
    except (ValueError, OSError) as exc:
        print(f"puppetcam-app: error: {exc}", file=sys.stderr)
        return 2


def register(subparsers):
    """Add ``puppetcam app`` (called by ``puppetcam.cli`` through the ``puppetcam.commands`` entry point)."""
    p = subparsers.add_parser("app", help="the desktop keyframing studio (PyQt6)",
                              description="Open the desktop app: camera views with the fit overlay, 3D view, "
                                          "timeline. With no camera or video it opens a bundled sample session.")
    add_arguments(p)
    p.set_defaults(func=run, compiles=True)


def display_problem(environ=None, platform=None, find_library=None):
    """Why the app's window cannot open on this machine, or None. Checked before Qt is loaded, because Qt ends
    the process when its platform plugin cannot start. Only Linux is checked (elsewhere Qt has its own)."""
    import ctypes.util
    env = os.environ if environ is None else environ
    find = find_library or ctypes.util.find_library
    if env.get("QT_QPA_PLATFORM") or (platform or sys.platform) != "linux":
        return None  # a platform the user chose (offscreen, vnc, ...), or not Linux
    if not env.get("DISPLAY") and not env.get("WAYLAND_DISPLAY"):
        return "there is no display here (neither DISPLAY nor WAYLAND_DISPLAY is set)"
    if not env.get("WAYLAND_DISPLAY") and find("xcb-cursor") is None:
        return ("Qt's X11 plugin needs the system library libxcb-cursor0, which is not installed "
                "(Debian/Ubuntu: sudo apt install libxcb-cursor0)")
    return None


def run(args):
    problem = display_problem()
    if problem is not None:
        asked = args.project or args.camera or args.video
        if asked:
            raise OSError(f"cannot open the app's window: {problem}")
        return _demo_instead(args, problem)
    from .main import run as run_app  # Qt is imported here, when the command runs
    return run_app(args)


def _demo_instead(args, problem):
    """No window possible and no source asked for: do the app's first job headless, the demo on its sample."""
    from puppetcam.cli import demo
    sample = args.sample if args.sample in demo.KEYS else "keyframes"
    print(f"puppetcam app: cannot open a window: {problem}.\n"
          f"Running the headless demo on the bundled sample '{sample}' instead (what `puppetcam demo` does). "
          f"On a desktop this command opens the app; here, `xvfb-run -a puppetcam app` runs it on a virtual "
          f"screen.\n", file=sys.stderr)
    return demo.run_sample(sample, out="out/demo")
