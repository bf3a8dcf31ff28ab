"""``puppetcam synth``: render the puppet through synthetic cameras into a session folder with ground truth."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..model.puppet import default_puppet_path, load_puppet

# bounds on the options, so that a typing slip is refused at once instead of filling the disk: a rig of up to 16
# cameras, images from 16 to 4096 pixels a side (4K), the frame rates an export takes (1 to 1000), and at most
# MAX_IMAGES rendered images in all (frames times cameras: 10 minutes of 30 fps video from 4 cameras, some 1.5 GB
# of 640x480 MJPG and several hours of rendering)
MAX_CAMERAS = 16
MIN_SIZE, MAX_SIZE = 16, 4096
MAX_KEYS = 1000
MIN_SPEED, MAX_SPEED = 0.01, 100.0
MAX_IMAGES = 72_000
HOLD_S, MOVE_S = 0.5, 0.35  # keyframes: each held pose, each move between two (what the frame count is made of)
BYTES_PER_PIXEL = {"mjpg": 0.07, "ffv1": 1.5}  # roughly, for the message: the sample videos, a lossless codec


def register(sub):
    p = sub.add_parser(
        "synth", help="render a synthetic multi-camera session (with ground truth)",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Renders the puppet (wooden bones, coloured markers, an animator's hand, a cluttered room, "
                    "webcam noise and colour shifts) through cameras on an arc in front of it, and writes a "
                    "session folder in the layout 'puppetcam record' writes, plus truth.json with every "
                    "marker's exact projection and visibility. --samples regenerates sample_videos/ "
                    "(deterministic: fixed seeds). At most "
                    f"{MAX_IMAGES:,} images are rendered (frames times cameras).")
    p.add_argument("--puppet", metavar="FILE", default=None, help="puppet definition (default: the bundled mannequin)")
    p.add_argument("--motion", metavar="MOTION", default="keyframes",
                   help="'keyframes' (held poses with moves between them), a BVH file (CMU joint names) or "
                        "'deepmimic:NAME' (a DeepMimic clip: walk, kick, punch, and with ../shared/motion "
                        "also backflip, cartwheel, crawl, getup_facedown, getup_faceup, jump, roll, run, spin, "
                        "spinkick)")
    p.add_argument("--cameras", type=int, default=2, help=f"number of cameras, 1 to {MAX_CAMERAS}")
    p.add_argument("--out", metavar="DIR", help="session folder to write")
    p.add_argument("--calib-dir", metavar="DIR", default=None,
                   help="also write each camera's intrinsics YAML here (default: only inside the session)")
    p.add_argument("--width", type=int, default=640, help=f"image width in pixels, {MIN_SIZE} to {MAX_SIZE}")
    p.add_argument("--height", type=int, default=480, help=f"image height in pixels, {MIN_SIZE} to {MAX_SIZE}")
    p.add_argument("--fps", type=float, default=30.0, help="frame rate, 1 to 1000")
    p.add_argument("--keys", type=int, default=5, help=f"keyframes: number of held poses, 2 to {MAX_KEYS}")
    p.add_argument("--speed", type=float, default=1.0,
                   help=f"BVH and DeepMimic: playback speed, {MIN_SPEED:g} to {MAX_SPEED:g}")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--disturbance", type=float, default=0.3, help="strength of camera effects, 0..1")
    p.add_argument("--no-clutter", action="store_true", help="plain wall behind the puppet")
    p.add_argument("--no-distractors", action="store_true", help="no marker-coloured objects in the room")
    p.add_argument("--codec", choices=["mjpg", "ffv1"], default="mjpg")
    p.add_argument("--overwrite", action="store_true", help="replace a session already in --out")
    p.add_argument("--scenario", metavar="NAME", default=None,
                   help="render a stress scenario instead (what 'puppetcam bench robust' runs): "
                        "baseline, rods, small_markers, large_markers, top_light, side_light, random_poses, "
                        "real_5fps, real_10fps, real_30fps, hidden_torso, hands, motion_blur, drift, jpeg60, hd, "
                        "cameras1, cameras3, cameras4, stress_mix (its own cameras, size and frame rate)")
    p.add_argument("--frames", type=int, default=60, help="with --scenario: frame-sets to render")
    p.add_argument("--shots", type=int, default=0, metavar="N",
                   help="render a shot set instead: N images of one held pose (1 to 16) from one camera moved "
                        "--spacing degrees around it (or --turntable), as shot01.png ..., truth.json and the "
                        "camera's calibration cam0.calib.yaml")
    p.add_argument("--spacing", type=float, default=45.0, help="with --shots: degrees between shots")
    p.add_argument("--turntable", action="store_true",
                   help="with --shots: the camera fixed, the puppet turned between shots")
    p.add_argument("--move", type=float, default=0.0,
                   help="with --shots: move a limb between two shots by this share of the height (e.g. 0.1)")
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
    if args.scenario is not None:
        return _scenario(args, puppet)
    if args.shots:
        return _shots(args, puppet)
    check_options(args)
    rng = np.random.default_rng(args.seed)
    if args.motion == "keyframes":
        check_images(args, keyframe_frames(args.keys, args.fps))
        motion = keyframe_motion(puppet, rng, keys=args.keys, fps=args.fps, hold_s=HOLD_S, move_s=MOVE_S)
    elif args.motion.startswith("deepmimic:"):
        from ..synth.deepmimic import find_deepmimic_clip, load_deepmimic, retarget_deepmimic

        clip = load_deepmimic(find_deepmimic_clip(args.motion.split(":", 1)[1]))
        check_images(args, clip_frames(clip.duration_s, args.fps, args.speed),
                     what=f"{args.motion} played at {args.speed:g}x")
        motion = retarget_deepmimic(puppet, clip, fps=args.fps, speed=args.speed)
    else:
        path = Path(args.motion)
        if path.suffix.lower() != ".bvh":
            raise ValueError(f"--motion must be 'keyframes' or a .bvh file or 'deepmimic:NAME', "
                             f"got {args.motion!r}")
        bvh = load_bvh(path)
        check_images(args, bvh_frames(bvh, args.fps, args.speed), what=f"{path} played at {args.speed:g}x")
        motion = retarget_bvh(puppet, bvh, fps=args.fps, speed=args.speed)
    cameras = ring_of_cameras(args.cameras, width=args.width, height=args.height,
                              focal_px=600.0 * args.width / 640.0)
    folder = write_synth_session(args.out, puppet, motion, cameras, rng, calib_dir=args.calib_dir,
                                 clutter=not args.no_clutter, distractors=not args.no_distractors,
                                 disturbance=args.disturbance, codec=args.codec, overwrite=args.overwrite)
    print(f"wrote {folder}: {motion.frames} frames x {len(cameras)} cameras")
    return 0


def _shots(args, puppet):
    import numpy as np

    from ..model.kinematics import pose_from_angles
    from ..synth.motion import key_poses
    from ..synth.shots import orbit_shots, turntable_shots, write_shot_folder

    _check_range(args.shots, 1, 16, "--shots")
    _check_range(args.spacing, 1.0, 180.0, "--spacing", " degrees")
    _check_range(args.width, MIN_SIZE, MAX_SIZE, "--width", " pixels")
    _check_range(args.height, MIN_SIZE, MAX_SIZE, "--height", " pixels")
    if not 0.0 <= args.move < 0.5:
        raise ValueError(f"--move must be from 0 to 0.5 of the height, got {args.move!r}")
    rng = np.random.default_rng(args.seed)
    make = turntable_shots if args.turntable else orbit_shots
    # key poses (within 55 % of the joint ranges), as the samples use: the figure keeps most markers in view
    synthetic = make(puppet, rng, n_shots=args.shots, spacing_deg=args.spacing, width=args.width,
                     height=args.height, focal_px=600.0 * args.width / 640.0, move_fraction=args.move,
                     pose=pose_from_angles(puppet, key_poses(puppet, rng, 1)[0]))
    folder = write_shot_folder(args.out, puppet, synthetic, rng, overwrite=args.overwrite, calib_dir=args.calib_dir)
    moved = f", {synthetic.moved_joint} moved before shot {synthetic.moved_before + 1}" if args.move else ""
    calib = folder / f"{synthetic.shot_set[0].camera_id}.calib.yaml"
    print(f"wrote {folder}: {args.shots} shots {args.spacing:g} degrees apart"
          f"{' on a turntable' if args.turntable else ''}{moved}; the camera's true intrinsics in {calib.name} "
          f"(puppetcam shots {folder} --calibration {calib})")
    return 0


def _scenario(args, puppet):
    from ..synth.scenarios import get_scenario, write_scenario_session

    scenario = get_scenario(args.scenario)
    _check_range(args.frames, 1, MAX_IMAGES // scenario.cameras, "--frames")
    folder = write_scenario_session(args.out, puppet, scenario, args.frames, seed=args.seed, codec=args.codec,
                                    overwrite=args.overwrite)
    print(f"wrote {folder}: scenario {scenario.name} ({scenario.summary}), {args.frames} frame-sets x "
          f"{scenario.cameras} cameras")
    return 0


def _check_range(value, low, high, option, unit=""):
    if not low <= value <= high:  # (NaN fails too)
        raise ValueError(f"{option} must be from {low:g} to {high:g}{unit}, got {value!r}")


def check_options(args):
    """ValueError naming the option for a number of cameras, an image size, a frame rate, a number of keys, a speed
    or a disturbance out of bounds."""
    from ..export.common import check_fps

    _check_range(args.cameras, 1, MAX_CAMERAS, "--cameras")
    _check_range(args.width, MIN_SIZE, MAX_SIZE, "--width", " pixels")
    _check_range(args.height, MIN_SIZE, MAX_SIZE, "--height", " pixels")
    check_fps(args.fps, name="--fps")
    _check_range(args.keys, 2, MAX_KEYS, "--keys")
    _check_range(args.speed, MIN_SPEED, MAX_SPEED, "--speed")
    _check_range(args.disturbance, 0.0, 1.0, "--disturbance")


def keyframe_frames(keys, fps):
    """The frames of :func:`puppetcam.synth.motion.keyframe_motion` with ``keys`` holds at ``fps``."""
    return keys * int(round(HOLD_S * fps)) + (keys - 1) * int(round(MOVE_S * fps))


def clip_frames(duration_s, fps, speed):
    """The frames of a clip ``duration_s`` long resampled to ``fps`` playing at ``speed`` (as the retargeters make
    them, to a frame)."""
    duration = duration_s / speed
    if not (math.isfinite(duration) and duration >= 0):
        raise ValueError(f"the clip's length ({duration_s!r} s) is no duration")
    return int(math.floor(duration * fps + 1e-9 * fps)) + 1 if duration * fps < 1e12 else math.inf


def bvh_frames(bvh, fps, speed):
    """The frames of a BVH clip resampled to ``fps`` playing at ``speed`` (as :func:`retarget_bvh` makes them)."""
    return clip_frames((bvh.frames - 1) * bvh.frame_time_s, fps, speed)


def check_images(args, frames, what="the keyframe motion"):
    """ValueError saying how many images and bytes it would take when ``frames`` times the cameras is more than
    :data:`MAX_IMAGES`."""
    images = frames * args.cameras
    if images > MAX_IMAGES:
        size = images * args.width * args.height * BYTES_PER_PIXEL[args.codec] / 1e9
        raise ValueError(f"{what} at {args.fps:g} fps is {frames:,} frames: with {args.cameras} cameras that would "
                         f"render {images:,} images (about {size:.3g} GB of video); at most {MAX_IMAGES:,} are "
                         f"rendered: lower --fps, --keys or --cameras")
