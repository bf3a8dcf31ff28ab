"""``puppetcam calibrate board|intrinsics|rig|puppet``: print a board, calibrate a camera, calibrate a camera rig,
measure the puppet and its cameras from the puppet itself (:mod:`.selfcal`)."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from .options import add_board_arguments, board_from_args, parse_assignments

BOARD_HELP = """\
Draw a printable calibration board as a PNG at true size (its dpi is stored in the file: print at 100 %,
no "fit to page"), and write its description next to it (same name, .json) for the other calibrate
commands. After printing, measure a square with a ruler; if it is not exactly --square-mm, pass the
measured size when calibrating. Glue the print to something flat and rigid.
The default ChArUco board of 7x5 squares of 35 mm fits on A4 or US Letter.
"""

INTRINSICS_HELP = """\
Calibrate one camera's intrinsics (focal length, principal point, lens distortion) from views of the
board, and write them as OpenCV FileStorage YAML (camera_matrix, distortion_coefficients, image_width,
image_height, rms, board), which OpenCV's own tools read too.

Record a video (or take 20-40 photos) while moving the board through the whole picture: near the
corners and edges, near and far, and tilted 30-45 degrees in different directions. Keep exposure and
focus fixed and avoid motion blur. The command detects the board, keeps up to --max-views well-spread
views, calibrates, and reports the RMS reprojection error (under 0.5 px is good) and how much of the
image the views covered, with warnings when the views are too few or too alike.

Without any calibration puppetcam uses a default guess: principal point at the image centre and a 60
degree horizontal field of view (the solver's free-view mode needs nothing more).
"""

RIG_HELP = """\
Calibrate the relative poses of two or more cameras, each already calibrated, from a recording in which
the ChArUco board is seen by several cameras at the same time, and write a rig file (JSON) for the
solver's locked-rig mode. The rig frame is the reference camera's frame (the first camera unless
--reference), in metres as given by the board's --square-mm.
"""


def register(sub):
    parser = sub.add_parser("calibrate", help="print a calibration board; calibrate cameras, rigs and the puppet",
                            description="Camera calibration. 'board' draws the board to print, 'intrinsics' "
                                        "calibrates one camera, 'rig' the poses of several cameras, 'puppet' "
                                        "measures the puppet and its cameras from poses of the puppet.")
    kinds = parser.add_subparsers(dest="calibrate", metavar="WHAT", required=True)

    p = kinds.add_parser("board", help="draw a printable ChArUco board or chessboard (PNG + JSON)",
                         description=BOARD_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, metavar="PNG", help="board image to write, e.g. board.png")
    p.add_argument("--dpi", type=float, default=300.0, help="printer resolution (default 300)")
    p.add_argument("--margin-mm", type=float, default=10.0, help="white margin around the board (default 10)")
    add_board_arguments(p, with_file=False)
    p.set_defaults(func=_board)

    p = kinds.add_parser("intrinsics", help="calibrate one camera from board views (writes OpenCV YAML)",
                         description=INTRINSICS_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--source", required=True, metavar="VIDEO_OR_DIR_OR_DEVICE",
                   help="video file, image folder or frame_%%04d.png pattern, or a camera (0, /dev/video2)")
    p.add_argument("--out", required=True, metavar="YAML", help="intrinsics file to write, e.g. calib/cam0.yaml")
    p.add_argument("--camera-name", default="", help="name stored in the file (e.g. cam0)")
    p.add_argument("--step", type=int, help="look at every N-th frame (default 1 for images, 5 for video)")
    p.add_argument("--max-frames", type=int, help="stop after examining this many frames")
    p.add_argument("--max-views", type=int, default=40, help="views kept for the fit (default 40)")
    p.add_argument("--fix-k3", choices=["auto", "yes", "no"], default="auto",
                   help="hold the k3 distortion term at 0 (auto: when fewer than 15 views are used)")
    p.add_argument("--seconds", type=float, default=30.0, help="for a camera: how long to capture (default 30)")
    p.add_argument("--width", type=int, help="for a camera: requested width")
    p.add_argument("--height", type=int, help="for a camera: requested height")
    p.add_argument("--fps", type=float, help="for a camera: requested frame rate")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_board_arguments(p)
    p.set_defaults(func=_intrinsics)

    p = kinds.add_parser("rig", help="calibrate the relative poses of several cameras (writes rig JSON)",
                         description=RIG_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--session", metavar="SESSION_DIR", help="a recorded session (see 'puppetcam record')")
    src.add_argument("--video", action="append", metavar="CAM=VIDEO",
                     help="a camera's video, e.g. cam0=a.avi; repeat per camera (frames are paired by index)")
    p.add_argument("--calibration", action="append", default=[], metavar="CAM=YAML",
                   help="a camera's intrinsics (default for a session: the calibration recorded with it)")
    p.add_argument("--out", required=True, metavar="RIG_JSON", help="rig file to write, e.g. calib/rig.json")
    p.add_argument("--reference", help="camera whose frame is the rig frame (default: the first)")
    p.add_argument("--step", type=int, default=5, help="look at every N-th set (default 5)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_board_arguments(p)
    p.set_defaults(func=_rig)

    from .selfcal import register as register_puppet

    register_puppet(kinds)


def _board(args):
    from ..calibration.board import save_board_json, save_board_png

    spec = board_from_args(args)
    out = Path(args.out)
    if out.suffix.lower() != ".png":
        raise ValueError(f"--out must be a .png file, got {out}")
    image = save_board_png(spec, out, dpi=args.dpi, margin_m=args.margin_mm / 1000.0)
    save_board_json(spec, out.with_suffix(".json"))
    h, w = image.shape[:2]
    mm = 25.4 / args.dpi
    print(f"wrote {out} ({w}x{h} px = {w * mm:.0f} x {h * mm:.0f} mm at {args.dpi:g} dpi) "
          f"and {out.with_suffix('.json')}")
    print(f"board: {spec.describe()}; print at 100 % and check that a square measures {spec.square_m * 1000:g} mm")
    return 0


def _timed(frames, seconds):
    end = time.monotonic() + seconds
    for frame in frames:
        yield frame
        if time.monotonic() >= end:
            return


def _intrinsics(args):
    from ..calibration.intrinsics import calibrate_views, collect_views
    from ..calibration.yaml_io import save_calibration_result
    from ..capture import source_from_spec, source_kind
    from ..progress import Progress

    spec = board_from_args(args)
    out = Path(args.out)
    if out.suffix.lower() not in (".yaml", ".yml"):
        raise ValueError(f"--out must end in .yaml or .yml (OpenCV picks the format by name), got {out}")
    if args.step is not None and args.step < 1:
        raise ValueError(f"--step must be >= 1, got {args.step}")
    given = [opt for opt, value in {"--width": args.width, "--height": args.height, "--fps": args.fps}.items()
             if value is not None]
    if given and source_kind(args.source) != "device":
        raise ValueError(f"{', '.join(given)} set a camera's mode and cannot apply to {args.source} (not a camera)")
    source = source_from_spec(args.source, camera_id=args.camera_name or "cam0", width=args.width,
                              height=args.height, fps=args.fps)
    with source:
        props = source.properties
        step = args.step or (1 if props.kind == "images" else 5)
        frames = iter(source)
        if props.live:
            print(f"capturing {args.seconds:g} s from {props.name}: move the board through the whole picture",
                  file=sys.stderr)
            frames = _timed(frames, args.seconds)
        total = math.ceil(props.frame_count / step) if props.frame_count else None
        if total is not None and args.max_frames:
            total = min(total, args.max_frames)
        with Progress(total, desc="finding the board", disable=args.quiet) as bar:
            views, size, examined = collect_views(
                frames, spec, step=step, max_frames=args.max_frames,
                progress=lambda done, found: bar.update(1, postfix=f"board in {found}"))
    fix = {"auto": None, "yes": True, "no": False}[args.fix_k3]
    result = calibrate_views(views, size, spec, max_views=args.max_views, fix_k3=fix, frames_examined=examined,
                             warn=False)
    save_calibration_result(out, result, camera_name=args.camera_name)
    print(result.summary())
    print(f"wrote {out}")
    return 0


def _rig(args):
    from ..calibration.rig import collect_rig_views, estimate_rig
    from ..calibration.rig_file import save_rig
    from ..calibration.yaml_io import load_intrinsics
    from ..capture import MultiCapture, VideoFileSource, load_session, open_session
    from ..progress import Progress

    spec = board_from_args(args)
    if args.step < 1:
        raise ValueError(f"--step must be >= 1, got {args.step}")
    if args.session:
        session = load_session(args.session)
        ids = list(session.camera_ids)
        calib_paths = {c.camera_id: str(c.calibration) for c in session.cameras if c.calibration is not None}
        multi = open_session(args.session)
        total = session.sets
    else:
        videos = parse_assignments(args.video, "--video")
        ids = list(videos)
        calib_paths = {}
        multi = MultiCapture([VideoFileSource(path, camera_id=cid) for cid, path in videos.items()])
        total = None
    if len(ids) < 2:
        raise ValueError("a rig needs at least two cameras")
    calib_paths.update(parse_assignments(args.calibration, "--calibration", ids))
    missing = [cid for cid in ids if cid not in calib_paths]
    if missing:
        raise ValueError(f"no intrinsics for {', '.join(missing)}: calibrate each camera first ('puppetcam "
                         f"calibrate intrinsics') and pass --calibration {missing[0]}=FILE")
    intrinsics = {cid: load_intrinsics(calib_paths[cid]) for cid in ids}
    if args.reference is not None and args.reference not in ids:
        raise ValueError(f"--reference {args.reference!r} is not one of the cameras {', '.join(ids)}")
    with multi:
        for cid, props in multi.properties().items():
            intr = intrinsics[cid]
            if props is not None and props.size != (intr.width, intr.height):
                raise ValueError(f"{cid}: video is {props.width}x{props.height} but {calib_paths[cid]} is for "
                                 f"{intr.width}x{intr.height}")
        with Progress(math.ceil(total / args.step) if total else None, desc="finding the board",
                      disable=args.quiet) as bar:
            observations = collect_rig_views(multi, spec, step=args.step,
                                             progress=lambda done, kept: bar.update(1, postfix=f"{kept} shared"))
    rig = estimate_rig(observations, intrinsics, reference=args.reference, board=spec)
    save_rig(args.out, rig)
    print(f"rig of {len(ids)} cameras from {rig.sets} sets, RMS {rig.rms_px:.3f} px; frame of {rig.reference}")
    for cam in rig.cameras:
        c = cam.centre_in_rig
        print(f"  {cam.camera_id}: centre at ({c[0]:+.3f}, {c[1]:+.3f}, {c[2]:+.3f}) m, "
              f"{cam.observations} views, RMS {cam.rms_px:.3f} px")
    print(f"wrote {args.out}")
    return 0
