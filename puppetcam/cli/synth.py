"""``puppetcam synth``: render the puppet through synthetic cameras into a session folder with ground truth."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..model.puppet import default_puppet_path, load_puppet


def register(sub):
    p = sub.add_parser(
        "synth", help="render a synthetic multi-camera session (with ground truth)",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Renders the puppet (wooden bones, coloured markers, an animator's hand, a cluttered room, "
                    "webcam noise and colour shifts) through cameras on an arc in front of it, and writes a "
                    "session folder in the layout 'puppetcam record' writes, plus truth.json with every "
                    "marker's exact projection and visibility. --samples regenerates sample_videos/ "
                    "(deterministic: fixed seeds).")
    p.add_argument("--puppet", metavar="FILE", default=None, help="puppet definition (default: the bundled mannequin)")
    p.add_argument("--motion", metavar="MOTION", default="keyframes",
                   help="'keyframes' (held poses with moves between them), a BVH file (CMU joint names) or "
                        "'deepmimic:NAME' (a DeepMimic clip: walk, kick, punch, and with ../shared/motion "
                        "also backflip, cartwheel, crawl, getup_facedown, getup_faceup, jump, roll, run, spin, "
                        "spinkick)")
    p.add_argument("--cameras", type=int, default=2, help="number of cameras")
    p.add_argument("--out", metavar="DIR", help="session folder to write")
    p.add_argument("--calib-dir", metavar="DIR", default=None,
                   help="also write each camera's intrinsics YAML here (default: only inside the session)")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--fps", type=float, default=30.0)
    p.add_argument("--keys", type=int, default=5, help="keyframes: number of held poses")
    p.add_argument("--speed", type=float, default=1.0, help="BVH and DeepMimic: playback speed")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--disturbance", type=float, default=0.3, help="strength of camera effects, 0..1")
    p.add_argument("--no-clutter", action="store_true", help="plain wall behind the puppet")
    p.add_argument("--no-distractors", action="store_true", help="no marker-coloured objects in the room")
    p.add_argument("--codec", choices=["mjpg", "ffv1"], default="mjpg")
    p.add_argument("--overwrite", action="store_true", help="replace a session already in --out")
    p.add_argument("--samples", action="store_true",
                   help="regenerate the bundled sample sessions (sample_videos/ and calib/samples/) and exit")
    p.set_defaults(func=_run)


def _run(args):
    import numpy as np

    from ..synth import samples
    from ..synth.bvh_motion import load_bvh
    from ..synth.motion import keyframe_motion
    from ..synth.retarget import retarget_bvh
    from ..synth.session import ring_of_cameras, write_synth_session

    puppet = load_puppet(args.puppet or default_puppet_path())
    if args.samples:
        for folder in samples.make_samples(puppet):
            print(f"wrote {folder}")
        return 0
    if not args.out:
        raise ValueError("--out is required (or use --samples)")
    if args.cameras < 1:
        raise ValueError(f"--cameras must be at least 1, got {args.cameras}")
    if not 0.0 <= args.disturbance <= 1.0:
        raise ValueError(f"--disturbance must be in [0, 1], got {args.disturbance}")
    if args.keys < 2:
        raise ValueError(f"--keys must be at least 2, got {args.keys}")
    rng = np.random.default_rng(args.seed)
    if args.motion == "keyframes":
        motion = keyframe_motion(puppet, rng, keys=args.keys, fps=args.fps)
    elif args.motion.startswith("deepmimic:"):
        from ..synth.deepmimic import find_deepmimic_clip, load_deepmimic, retarget_deepmimic

        clip = load_deepmimic(find_deepmimic_clip(args.motion.split(":", 1)[1]))
        motion = retarget_deepmimic(puppet, clip, fps=args.fps, speed=args.speed)
    else:
        path = Path(args.motion)
        if path.suffix.lower() != ".bvh":
            raise ValueError(f"--motion must be 'keyframes' or a .bvh file or 'deepmimic:NAME', "
                             f"got {args.motion!r}")
        motion = retarget_bvh(puppet, load_bvh(path), fps=args.fps, speed=args.speed)
    cameras = ring_of_cameras(args.cameras, width=args.width, height=args.height,
                              focal_px=600.0 * args.width / 640.0)
    folder = write_synth_session(args.out, puppet, motion, cameras, rng, calib_dir=args.calib_dir,
                                 clutter=not args.no_clutter, distractors=not args.no_distractors,
                                 disturbance=args.disturbance, codec=args.codec, overwrite=args.overwrite)
    print(f"wrote {folder}: {motion.frames} frames x {len(cameras)} cameras")
    return 0
