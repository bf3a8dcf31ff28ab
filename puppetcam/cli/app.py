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


def register(subparsers):
    p = subparsers.add_parser("app", help="the desktop keyframing studio (PyQt6)",
                              description="Open the desktop app: camera views with the fit overlay, 3D view, "
                                          "timeline. With no camera or video it opens a bundled sample session.")
    p.add_argument("--project", metavar="FILE", help="open this project file")
    p.add_argument("--camera", action="append", default=[], metavar="N", help="a live camera; repeatable")
    add_mode_arguments(p)
    p.add_argument("--video", action="append", default=[], metavar="FILE",
                   help="a video file per camera, or a session folder; repeatable")
    p.add_argument("--calibration", action="append", default=[], metavar="YAML", help="intrinsics per --video")
    p.add_argument("--sample", default="keyframes", help="sample session to open when no source is given")
    p.add_argument("--fps", type=float, default=30.0, help="project frame rate")
    p.add_argument("--autosave-dir", default=None, help="where an untitled project autosaves")
    p.set_defaults(func=run)


def run(args):
    from app.main import run as run_app  # Qt is imported here, when the command runs
    return run_app(args)
