"""``puppetcam replay``: a recorded session (or videos) to keyframes, animation files and pictures of the fit."""

from __future__ import annotations

import argparse


def register(sub):
    p = sub.add_parser(
        "replay", help="replay a recorded session or videos into keyframes and animation files",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Detects the markers in every frame-set, solves the pose (warm from the previous frame, cold "
                    "when the fit is lost, with the camera rig locked once it is known) and makes keys: one per "
                    "held pose (--keys holds, the way an animator poses a puppet), one per frame (--keys every: "
                    "motion capture) or every Nth frame (--keys nth --nth N). Writes the project file, BVH, glTF, "
                    "a JSON table, per-frame fit figures (frames.csv, fit_plot.png) and, with --overlay, a video "
                    "per camera showing the measured markers and the fitted model, into --out.")
    p.add_argument("sources", nargs="+", metavar="SESSION_OR_VIDEO",
                   help="a session folder (as 'puppetcam record' writes), or one video/image folder per camera")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    p.add_argument("--keys", choices=["holds", "every", "nth"], default="holds", help="which frames become keys")
    p.add_argument("--nth", type=int, default=10, help="with --keys nth: every this many frames")
    p.add_argument("--calibration", action="append", metavar="YAML",
                   help="intrinsics YAML per camera, in order (default: the session's, else a 60 degree FOV guess)")
    p.add_argument("--colours", action="append", metavar="PROFILE",
                   help="marker colour profile ('puppetcam colours learn'): once for every camera, or once per camera "
                        "in camera order (cameras see hues differently); default: the puppet's colours")
    p.add_argument("--puppet", metavar="FILE", help="puppet definition (default: the bundled mannequin)")
    p.add_argument("--overlay", action="store_true", help="also write overlay videos and pictures of the fit")
    p.add_argument("--fps", type=float, default=30.0, help="frame rate of the exported animation")
    p.add_argument("--height-m", type=float, default=None, help="export scale: the character's standing height")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args, *, name="animation"):
    from ..capture import load_session
    from ..export.common import check_fps, check_height_m
    from ..export.overlay import OverlayVideo
    from ..markers.profile import load_profile
    from ..model import default_puppet_path, load_puppet
    from ..pipeline import open_sources, replay
    from ..pipeline.outputs import write_outputs
    from ..progress import Progress

    if args.nth < 1:
        raise ValueError(f"--nth must be at least 1, got {args.nth}")
    check_fps(args.fps, name="--fps")  # before any work, not when the outputs are written at the end
    check_height_m(args.height_m, name="--height-m")
    puppet = load_puppet(args.puppet or default_puppet_path())
    profile = [load_profile(p) for p in args.colours] if args.colours else None
    _, _, ids = open_sources(args.sources, calibrations=args.calibration)  # checks the inputs before any work
    total = load_session(args.sources[0]).sets if len(args.sources) == 1 and _is_session(args.sources[0]) else None
    overlay = OverlayVideo(args.out, puppet, ids, fps=args.fps) if args.overlay else None
    with Progress(total, desc="replay") as bar:
        bar.enabled = bar.enabled and not args.quiet
        report = replay(args.sources, puppet, keys=args.keys, nth=args.nth, profile=profile,
                        calibrations=args.calibration, progress=bar,
                        on_frame=overlay.add if overlay is not None else None)
    if overlay is not None:
        overlay.close()
    paths = write_outputs(report, args.out, name=name, fps=args.fps, height_m=args.height_m, overlay=overlay)
    print(report.summary())
    print()
    for what, path in paths.items():
        print(f"{what:<22}{path}")
    return 0


def _is_session(path):
    from pathlib import Path

    from ..capture.session import MANIFEST_NAME

    return (Path(path) / MANIFEST_NAME).is_file()
