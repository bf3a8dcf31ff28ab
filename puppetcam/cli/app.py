"""``puppetcam app``: start the desktop app. Qt is imported only when the command runs, never at import."""

from __future__ import annotations


def register(subparsers):
    p = subparsers.add_parser("app", help="the desktop keyframing studio (PyQt6)",
                              description="Open the desktop app: camera views with the fit overlay, 3D view, "
                                          "timeline. With no camera or video it opens a bundled sample session.")
    p.add_argument("--project", metavar="FILE", help="open this project file")
    p.add_argument("--camera", action="append", default=[], metavar="N", help="a live camera; repeatable")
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
