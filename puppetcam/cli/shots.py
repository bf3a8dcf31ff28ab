"""``puppetcam shots``: a folder of shots (stills of held poses from one camera moved around the puppet, or a
turntable) to keys, each solved from all its pose's shots, with the held-pose check, and animation files."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..shots.folder import MANIFEST_NAME
from .options import add_bvh_names_argument


def register(sub):
    p = sub.add_parser(
        "shots", help="key held poses from several shots each (one webcam moved around the puppet, or a turntable)",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="One webcam is enough: pose the puppet, take two or three shots of it from places 30 degrees "
                    "or more apart (or turn it on a turntable), pose it again, and so on. This command detects the "
                    "markers in every shot, solves each held pose's shots together (each shot its own view, one "
                    "shared pose), checks the pose really was held (the puppet moved between shots N and M, and "
                    "which markers moved), and makes one key per pose. A shot with no marker found is skipped "
                    "with a note; a pose left with one shot is solved as one view and the summary says so. "
                    f"SHOT_FOLDER is a folder with a {MANIFEST_NAME} manifest naming which files (images, or "
                    "frames of a video) are shots of which pose and which camera took them, or a folder of "
                    "subfolders of images (one pose each), or a folder of images (one pose); or the name of "
                    "the bundled sample 'shots'. Writes the project (each key keeps its shots, their files "
                    "named relative to the project, so the key can be solved again after the colours or the "
                    "puppet change), BVH, glTF, a JSON table and shots.csv (per shot: markers found, its RMS in "
                    "the joint fit, its pose's verdict) into --out. docs/shots.md has the layout and the method.")
    p.add_argument("source", metavar="SHOT_FOLDER_OR_SAMPLE",
                   help="a shot folder, or 'shots' for the bundled sample sample_videos/shots")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    p.add_argument("--colours", action="append", metavar="PROFILE",
                   help="marker colour profile ('puppetcam colours learn'): once for every camera, or once per camera "
                        "in the folder's camera order; default: the puppet's colours")
    p.add_argument("--calibration", action="append", metavar="YAML",
                   help="intrinsics YAML: once for every camera or once per camera (default: the folder's, named "
                        f"in {MANIFEST_NAME}, else a 60 degree field of view guess)")
    p.add_argument("--puppet", metavar="TOML", help="puppet definition (default: the bundled mannequin)")
    p.add_argument("--name", default="shots", help="base name of the project and animation files")
    p.add_argument("--key-step", type=float, default=1.0, metavar="S", help="seconds between consecutive poses' keys")
    p.add_argument("--noise-px", type=float, default=None,
                   help="your detection's pixel noise, for the held-pose check's thresholds (default: 0.5)")
    p.add_argument("--camera-noise", action="append", default=[], metavar="ID=PX",
                   help="one camera's own pixel noise where cameras differ (repeatable): its shots weigh less in "
                        "the joint fit and its thresholds scale with it, e.g. --camera-noise cam1=1.5")
    p.add_argument("--fps", type=float, default=30.0, help="frame rate of the exported animation")
    p.add_argument("--height-m", type=float, default=None, help="export scale: the character's standing height")
    add_bvh_names_argument(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run, compiles=True)


def resolve_source(text):
    """The shot folder ``text`` names: an existing path, else a bundled sample's name."""
    from ..data import SAMPLE_SESSIONS, VIDEO_SESSIONS, sample_session

    path = Path(text)
    if path.exists():
        return path
    if text in SAMPLE_SESSIONS and text not in VIDEO_SESSIONS:
        return sample_session(text)
    raise FileNotFoundError(f"{path}: no such shot folder (the bundled sample is called 'shots')")


def run(args):
    from ..export.common import check_fps, check_height_m
    from ..export.names import joint_names
    from ..markers.profile import load_profile
    from ..model import default_puppet_path, load_puppet
    from ..pipeline.outputs import write_shot_outputs
    from ..pipeline.shot_keys import key_shots
    from ..progress import Progress
    from ..shots import HeldPoseOptions
    from ..shots.folder import load_shot_folder

    check_fps(args.fps, name="--fps")  # before any work
    check_height_m(args.height_m, name="--height-m")
    if not args.key_step > 0 or args.key_step == float("inf"):
        raise ValueError(f"--key-step must be a positive number of seconds, got {args.key_step!r}")
    held = None
    per_camera = {}
    for text in args.camera_noise:
        cid, _, px = text.partition("=")
        try:
            value = float(px)
        except ValueError:
            value = None
        if not cid or value is None or not 0 < value <= 50:
            raise ValueError(f"--camera-noise must be ID=PX with PX from 0 to 50 pixels, got {text!r}")
        per_camera[cid] = value
    if args.noise_px is not None or per_camera:
        if args.noise_px is not None and not 0 < args.noise_px <= 50:
            raise ValueError(f"--noise-px must be from 0 to 50 pixels, got {args.noise_px!r}")
        held = HeldPoseOptions(**({} if args.noise_px is None else {"noise_px": args.noise_px}),
                               camera_noise_px=per_camera)
    puppet = load_puppet(args.puppet or default_puppet_path())
    joint_names(puppet, args.bvh_names)  # a puppet the names do not cover: before any work
    profile = [load_profile(p) for p in args.colours] if args.colours else None
    folder = load_shot_folder(resolve_source(args.source))
    unknown = sorted(set(per_camera) - set(folder.camera_ids))
    if unknown:
        raise ValueError(f"--camera-noise names camera {unknown[0]!r}, not one of the folder's "
                         f"({', '.join(folder.camera_ids)})")
    out = Path(args.out)
    n, m = len(folder.poses), folder.n_shots
    print(f"keying {n} held pose{'s' * (n != 1)} from {m} shot{'s' * (m != 1)} in {folder.folder}")
    with Progress(folder.n_shots, desc="shots") as bar:
        bar.enabled = bar.enabled and not args.quiet
        report = key_shots(folder, puppet, profile=profile, calibrations=args.calibration,
                           key_step_s=args.key_step, project_dir=out, held=held, progress=bar)
    paths = write_shot_outputs(report, out, name=args.name, fps=args.fps, height_m=args.height_m,
                               bvh_names=args.bvh_names)
    print(report.summary())
    print()
    for what, path in paths.items():
        print(f"{what:<22}{path}")
    return 0 if report.keyed else 1
