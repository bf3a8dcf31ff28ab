"""``puppetcam app``: start the desktop app. Qt is imported only when the command runs, never at import."""

from __future__ import annotations

import argparse
import math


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
    parser.add_argument("--no-layout", action="store_true",
                        help="start with the default window layout and do not save it (the layout is kept "
                             "between runs otherwise)")
    return parser


def register(subparsers):
    p = subparsers.add_parser("app", help="the desktop keyframing studio (PyQt6)",
                              description="Open the desktop app: camera views with the fit overlay, 3D view, "
                                          "timeline. With no camera or video it opens a bundled sample session.")
    add_arguments(p)
    p.set_defaults(func=run)


def run(args):
    from app.main import run as run_app  # Qt is imported here, when the command runs
    return run_app(args)
