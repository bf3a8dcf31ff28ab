"""``puppetcam colours ...``: marker colour profiles (learn them from a frame, write the defaults)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..model.puppet import default_puppet_path, load_puppet


def register(sub):
    parser = sub.add_parser("colours", help="marker colour profiles: learn from a frame, write the defaults",
                            description="Marker colour profiles (JSON, 'format': 'puppetcam.colours').")
    kinds = parser.add_subparsers(dest="colours", metavar="ACTION", required=True)
    p = kinds.add_parser(
        "learn", help="sample the marker colours of an image at clicked positions",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Reads an image (PNG/JPEG, or frame --frame of a video) and a JSON of joint -> [x, y] "
                    "giving roughly where each marker is, samples the saturated pixels within --radius of each "
                    "position, and writes a profile with the learned hues (tolerances shrink to stay clear of "
                    "neighbouring colours). Colours not clicked keep the base profile's hue.")
    p.add_argument("image", help="image file, or a video file with --frame")
    p.add_argument("positions", help="JSON object: joint name -> [x, y] in pixels")
    p.add_argument("--out", "-o", required=True, metavar="FILE", help="profile to write (.json)")
    p.add_argument("--frame", type=int, default=None, help="read this frame of a video instead of an image")
    p.add_argument("--base", metavar="FILE", default=None,
                   help="profile to start from (default: the puppet definition's colours)")
    p.add_argument("--puppet", metavar="FILE", default=None, help="puppet definition (default: the bundled mannequin)")
    p.add_argument("--radius", type=float, default=5.0, help="sampling radius around each position, pixels")
    p.set_defaults(func=_learn)
    p = kinds.add_parser("default", help="write the puppet definition's default colour profile")
    p.add_argument("--out", "-o", required=True, metavar="FILE")
    p.add_argument("--puppet", metavar="FILE", default=None)
    p.set_defaults(func=_default)


def _read_image(path, frame):
    import cv2

    if frame is None:
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is None:
            raise ValueError(f"{path}: cannot read an image (missing file or unknown format)")
        return image
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    try:
        if not cap.isOpened():
            raise ValueError(f"{path}: cannot open the video")
        cap.set(cv2.CAP_PROP_POS_FRAMES, frame)
        ok, image = cap.read()
        if not ok:
            raise ValueError(f"{path}: no frame {frame}")
        return image
    finally:
        cap.release()


def _learn(args):
    from ..markers.profile import default_profile, learn_profile, load_positions, load_profile, save_profile

    puppet = load_puppet(args.puppet or default_puppet_path())
    base = load_profile(args.base) if args.base else default_profile(puppet)
    base.check_joints(puppet.marker_names)
    positions = load_positions(args.positions)
    unknown = [j for j in positions if j not in puppet.marker_names]
    if unknown:
        raise ValueError(f"{args.positions}: names joints the puppet has no marker on: {', '.join(unknown)}")
    image = _read_image(Path(args.image), args.frame)
    profile = learn_profile(image, positions, base=base, radius_px=args.radius)
    save_profile(args.out, profile)
    for old, new in zip(base.colours, profile.colours):
        print(f"{new.name:>12}: hue {old.hue_deg:6.1f} -> {new.hue_deg:6.1f} deg, tolerance {new.hue_tolerance_deg:4.1f}")
    print(f"wrote {args.out}")
    return 0


def _default(args):
    from ..markers.profile import default_profile, save_profile

    puppet = load_puppet(args.puppet or default_puppet_path())
    save_profile(args.out, default_profile(puppet))
    print(f"wrote {args.out}")
    return 0
