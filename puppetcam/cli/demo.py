"""``puppetcam demo``: the first thing to run. Replays a bundled sample session end to end."""

from __future__ import annotations

import argparse
from pathlib import Path
from types import SimpleNamespace

from .options import add_bvh_names_argument

KEYS = {"keyframes": "holds", "walk": "every"}  # held poses make keys; the walk is motion capture


def register(sub):
    p = sub.add_parser(
        "demo", help="replay a bundled sample session end to end (no camera needed)",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Replays a two-camera sample recording from sample_videos/ (rendered by the synthetic renderer "
                    "with known ground truth): detects the coloured markers, solves every frame, makes keys (one per "
                    "held pose for 'keyframes', every frame for the 'walk' motion capture) and writes the project, "
                    "BVH, glTF, JSON, an overlay video and picture per camera and a plot of the fit to --out.")
    p.add_argument("--sample", choices=sorted(KEYS), default="keyframes", help="which bundled session")
    p.add_argument("--out", default="out/demo", metavar="DIR", help="output folder (created)")
    add_bvh_names_argument(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_run, compiles=True)


def _run(args):
    return run_sample(args.sample, out=args.out, quiet=args.quiet, bvh_names=args.bvh_names)


def run_sample(sample, *, out="out/demo", quiet=False, bvh_names="puppet"):
    """Replay bundled sample ``sample`` into the folder ``out``; returns the exit code."""
    from ..data import sample_session
    from . import replay

    session = sample_session(sample)
    opts = SimpleNamespace(sources=[str(session)], out=out, keys=KEYS[sample], nth=10, calibration=None,
                           colours=None, puppet=None, overlay=True, fps=30.0, height_m=None, quiet=quiet,
                           stream=None, stream_wait=0.0, bvh_names=bvh_names, workers=None)
    print(f"replaying the bundled sample '{sample}' ({session})")
    code = replay.run(opts, name=sample)
    print(f"\nopen {Path(out) / f'{sample}.bvh'} in Blender (File > Import > Motion Capture (.bvh)), "
          f"or {Path(out) / 'overlay_cam0.avi'} to see the fit")
    return code
