"""``puppetcam record``: capture one to four cameras in lockstep into a session folder."""

from __future__ import annotations

import argparse
import math
import sys

from .options import parse_assignments

DESCRIPTION = """\
Record cameras in lockstep into SESSION_DIR: one video per camera (MJPG or FFV1 in AVI) and a
session.json manifest with every frame's timestamp, the cameras' modes and their calibration files.
Stop with Ctrl-C, SIGTERM or --seconds: the session is closed cleanly and complete. A recorder that is
killed (SIGKILL, a crash, a power cut) leaves a recoverable session: every frame's timestamp goes to a
camX.timestamps.tsv file as the frame reaches the video, and loading the session (replay, the app)
rebuilds it from the videos and those files; only what the encoders had not yet written out (under a
second) is lost.

A camera that fails while recording (unplugged, stalled) is marked disconnected, recording goes on with
the others, and it is reopened every second until it comes back; its missing frames are null in the
manifest. --camera also takes a video file or an image folder (transcoding into a session).
Find your cameras with 'v4l2-ctl --list-devices' (package v4l-utils).
"""

EPILOG = """\
examples:
  puppetcam record --camera 0 --out sessions/take1 --seconds 10
  puppetcam record --camera /dev/video0 --camera /dev/video2 --width 640 --height 480 --fps 30 \\
      --exposure 150 --calibration cam0=calib/cam0.yaml --calibration cam1=calib/cam1.yaml --out sessions/take2
"""


def register(sub):
    p = sub.add_parser("record", help="record cameras into a session folder (replayable)",
                       description=DESCRIPTION, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--camera", action="append", required=True, metavar="SOURCE",
                   help="camera index (0), device (/dev/video2), video file or image folder; repeat for each "
                        "camera (named cam0, cam1, ... in this order)")
    p.add_argument("--out", required=True, metavar="SESSION_DIR", help="session folder to create")
    p.add_argument("--width", type=int, help="requested frame width (default: the camera's current mode)")
    p.add_argument("--height", type=int, help="requested frame height")
    p.add_argument("--fps", type=float, help="requested frame rate")
    p.add_argument("--fourcc", default="MJPG",
                   help="requested camera pixel format (default MJPG: needed for two cameras on one USB bus)")
    p.add_argument("--exposure", type=float,
                   help="fix the exposure to this value in the driver's units (UVC: 100 us steps); default: auto")
    p.add_argument("--white-balance", type=float, metavar="KELVIN", help="fix the white balance; default: auto")
    p.add_argument("--codec", choices=["mjpg", "ffv1"], default="mjpg",
                   help="video codec of the session: mjpg (small) or ffv1 (lossless, ~10x larger, more CPU)")
    p.add_argument("--seconds", type=float, help="stop after this many seconds (default: until Ctrl-C)")
    p.add_argument("--calibration", action="append", default=[], metavar="CAM=FILE",
                   help="intrinsics YAML of a camera, e.g. cam0=calib/cam0.yaml (copied into the session)")
    p.add_argument("--timeout", type=float, default=2.0,
                   help="seconds to wait for a camera's frame before marking it stalled (default 2)")
    p.add_argument("--overwrite", action="store_true", help="replace a session already in SESSION_DIR")
    p.add_argument("--quiet", action="store_true", help="no status line")
    p.set_defaults(func=run)


def run(args):
    from ..capture import MultiCapture, SessionWriter, record, source_from_spec, source_kind, stop_on_interrupt
    from ..progress import Progress

    if len(args.camera) > 8:
        raise ValueError(f"--camera given {len(args.camera)} times; puppetcam records at most 8 cameras")
    if args.seconds is not None and not args.seconds > 0:
        raise ValueError(f"--seconds must be positive, got {args.seconds}")
    ids = [f"cam{i}" for i in range(len(args.camera))]
    camera_only = {"--width": args.width, "--height": args.height, "--fps": args.fps, "--exposure": args.exposure,
                   "--white-balance": args.white_balance}
    given = [opt for opt, value in camera_only.items() if value is not None]
    files = [spec for spec in args.camera if source_kind(spec) != "device"]
    if given and files:
        raise ValueError(f"{', '.join(given)} set a camera's mode and cannot apply to {files[0]} (not a camera)")
    calibrations = parse_assignments(args.calibration, "--calibration", ids)
    sources = [source_from_spec(spec, camera_id=cid, width=args.width, height=args.height, fps=args.fps,
                                fourcc=args.fourcc, exposure=args.exposure, white_balance_k=args.white_balance)
               for cid, spec in zip(ids, args.camera)]
    multi = MultiCapture(sources, timeout_s=args.timeout)
    with multi:
        props = multi.properties()
        for cid in ids:
            p = props[cid]
            fps = f"{p.fps:g} fps" if math.isfinite(p.fps) else "fps unknown"
            print(f"{cid}: {p.name} {p.width}x{p.height} {fps} {p.fourcc}".rstrip(), file=sys.stderr)
        fps = args.fps or multi.fps
        writer = SessionWriter(args.out, props, fps=fps, codec=args.codec, calibrations=calibrations,
                               overwrite=args.overwrite)
        total = int(round(args.seconds * fps)) if args.seconds and multi.live else None
        with stop_on_interrupt() as stop, writer, Progress(total, desc="recording", disable=args.quiet) as bar:
            def show(frameset):
                lost = [s.camera_id for s in frameset.status if s.state != "ok" and s.state != "ended"]
                skew = "" if math.isnan(frameset.skew_s) else f"skew {frameset.skew_s * 1000:.1f} ms"
                note = f" {', '.join(lost)} disconnected" if lost else ""
                bar.update(1, postfix=f"{skew}{note}")

            sets = record(multi, writer, seconds=args.seconds, stop=stop, on_set=show)
        stats = multi.stats()
    print(f"recorded {sets} sets into {args.out}" + (" (stopped by Ctrl-C)" if stop.is_set() else ""))
    for s in stats.cameras:
        extra = f", {s.state}: {s.reason}" if s.state not in ("ok", "ended") else ""
        print(f"  {s.camera_id}: {s.frames} frames, {s.missing} missing, {s.dropped} dropped, "
              f"{s.reconnects} reconnects{extra}")
    if not math.isnan(stats.skew_mean_s):
        print(f"  skew between cameras: mean {stats.skew_mean_s * 1000:.1f} ms, max {stats.skew_max_s * 1000:.1f} ms")
    return 0
