"""``puppetcam replay``: a recorded session (or videos) to keyframes, animation files and pictures of the fit."""

from __future__ import annotations

import argparse
import dataclasses

from .options import add_replay_arguments, replay_options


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
    add_replay_arguments(p)  # shared with puppetcam batch
    p.add_argument("--stream", metavar="[HOST:]PORT", default=None,
                   help="also stream every solved frame and key live (docs/stream.md), e.g. to the Blender add-on; "
                        "the frames then play at their recorded rate")
    p.add_argument("--stream-wait", type=float, default=0.0, metavar="S",
                   help="with --stream: wait up to this many seconds for a listener before replaying")
    p.add_argument("--workers", type=_workers, default="auto", metavar="N",
                   help="threads for the take: 1 reads, detects and solves one step after the other; N >= 2 decodes "
                        "the next frame-sets on a thread of their own and detects up to N cameras of a frame-set at "
                        "once (the solves stay in order); the result is the same to the last bit. auto: the cores "
                        "this process may use, at most one per camera (at least 2 with two cores)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run, compiles=True)


def run(args, *, name="animation"):
    from ..capture import load_session
    from ..capture.session import session_puppet
    from ..export.overlay import OverlayVideo
    from ..pipeline import open_sources, replay
    from ..pipeline.outputs import write_outputs
    from ..pipeline.parallel import check_workers, default_workers
    from ..progress import Progress

    own = session_puppet(args.sources[0]) if len(args.sources) == 1 and args.puppet is None else None
    if own is not None:
        print(f"puppet: {own} (the session's own; --puppet FILE replays with another)", flush=True)
    options = replay_options(args)
    puppet, profile = options.load(own)  # every option checked and every file read before any work
    if args.workers is not None:
        check_workers(args.workers, name="--workers")
    _, _, ids = open_sources(args.sources, calibrations=args.calibration)  # checks the inputs before any work
    # "auto": replay's own default for these cameras
    options = dataclasses.replace(options, workers=default_workers(len(ids)) if args.workers is None else args.workers)
    total = load_session(args.sources[0]).sets if len(args.sources) == 1 and _is_session(args.sources[0]) else None
    overlay = OverlayVideo(args.out, puppet, ids, fps=args.fps) if args.overlay else None
    publisher = _publisher(args, puppet, ids)  # before any work: a port in use stops the replay here
    on_frame = _frame_hook(overlay, publisher)
    try:
        with Progress(total, desc="replay") as bar:
            bar.enabled = bar.enabled and not args.quiet
            report = replay(args.sources, puppet, profile=profile, progress=bar, on_frame=on_frame,
                            on_key=publisher.publish_key if publisher is not None else None,
                            **options.replay_kwargs())
    finally:
        if publisher is not None:
            publisher.close()
    if overlay is not None:
        overlay.close()
    if publisher is not None:
        s = publisher.stats
        print(f"streamed {s.sent_poses} poses and {s.sent_keys} keys to {s.connections} listener(s) on "
              f"{publisher.host}:{publisher.port}; dropped {s.dropped_frames + s.dropped_poses}")
    paths = write_outputs(report, args.out, name=name, fps=options.fps, height_m=options.height_m, overlay=overlay,
                          bvh_names=options.bvh_names)
    print(report.summary())
    print()
    for what, path in paths.items():
        print(f"{what:<22}{path}")
    return 0


def _publisher(args, puppet, camera_ids):
    """The started Publisher of ``--stream`` (None without it), having waited ``--stream-wait`` for a listener."""
    if args.stream is None:
        return None
    from ..stream import Publisher, parse_address

    if not args.stream_wait >= 0:
        raise ValueError(f"--stream-wait must be 0 or more seconds, got {args.stream_wait}")
    host, port = parse_address(args.stream)
    publisher = Publisher(puppet, host=host, port=port, camera_ids=camera_ids, source="puppetcam replay").start()
    print(f"streaming on {host}:{publisher.port}", flush=True)
    if args.stream_wait > 0 and not publisher.wait_for_clients(1, args.stream_wait):
        print(f"no listener within {args.stream_wait:g} s: replaying anyway", flush=True)
    return publisher


def _frame_hook(overlay, publisher):
    """on_frame for replay: the overlay's, and with a stream each frame published at its recorded time."""
    if publisher is None:
        return overlay.add if overlay is not None else None
    import time
    start = []

    def hook(fit, images, cameras):
        if overlay is not None:
            overlay.add(fit, images, cameras)
        now = time.monotonic()
        if not start:
            start.append(now - fit.time_s)
        delay = start[0] + fit.time_s - now
        if delay > 0:  # paced: a listener sees the recording at its own rate
            time.sleep(delay)
        publisher.publish_frame(fit)
    return hook


def _is_session(path):
    from pathlib import Path

    from ..capture.session import MANIFEST_NAME

    return (Path(path) / MANIFEST_NAME).is_file()


def _workers(text):
    """--workers: a whole number, or "auto" (None: replay's default)."""
    return None if text == "auto" else int(text)


_workers.__name__ = "workers"  # argparse's message: "invalid workers value"
