"""``puppetcam export``: write a project's animation as BVH, glTF, and JSON/CSV tables."""

from __future__ import annotations

import argparse

from ..export.names import CONVENTIONS
from .options import add_bvh_names_argument


def register(sub):
    p = sub.add_parser(
        "export", help="write a project's animation as BVH, glTF (.gltf/.glb), JSON or CSV",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Samples the project's timeline at --fps and writes each file asked for. BVH and glTF import "
                    "into Blender and other 3D packages; JSON and CSV hold per-frame joint angles and world joint "
                    "positions for analysis. --height-m scales the figure to a character that tall (a 30 cm puppet "
                    "driving a 1.75 m character). Files are written atomically: a failed export leaves any "
                    "earlier file of that name as it was, and never touches the project. An export holds at most "
                    "200,000 frames, and a value a file cannot hold (NaN, infinity) is refused by name.")
    p.add_argument("project", metavar="PROJECT", help="project file (.puppetcam)")
    p.add_argument("--bvh", metavar="OUT.bvh", help="write BVH motion capture here")
    p.add_argument("--gltf", metavar="OUT.gltf|OUT.glb", help="write glTF 2.0 here (.gltf embeds the data)")
    p.add_argument("--gltf-bin", action="store_true", help="with a .gltf, put the data in a .bin beside it")
    p.add_argument("--json", metavar="OUT.json", help="write the per-frame table as JSON here")
    p.add_argument("--csv", metavar="OUT.csv", help="write the per-frame table as CSV here")
    p.add_argument("--fps", type=float, default=30.0, help="frame rate of the sampled animation, 1 to 1000")
    p.add_argument("--height-m", type=float, default=None,
                   help="scale the figure to this standing height in metres, 0.001 to 1000 (default: the puppet's "
                        "own size)")
    add_bvh_names_argument(p)
    p.add_argument("--gltf-names", choices=list(CONVENTIONS), default="puppet",
                   help="joint (bone) names in the glTF, as --bvh-names")
    p.add_argument("--no-gltf-mesh", dest="gltf_mesh", action="store_false",
                   help="glTF without the generated body (a box per bone) bound to the skin")
    p.add_argument("--gltf-sampling", choices=["auto", "sampled"], default="auto",
                   help="auto: keys with STEP/LINEAR when every key uses that mode, else samples at --fps")
    p.set_defaults(func=_run)


def _run(args):
    from ..export.bvh import write_bvh
    from ..export.common import check_fps, check_height_m
    from ..export.gltf import write_gltf
    from ..export.names import joint_names
    from ..export.tables import write_csv, write_json
    from ..project import load_project

    if not (args.bvh or args.gltf or args.json or args.csv):
        raise ValueError("nothing to export: give at least one of --bvh, --gltf, --json, --csv")
    check_fps(args.fps, name="--fps")  # before the project is read
    check_height_m(args.height_m, name="--height-m")
    project = load_project(args.project)
    timeline = project.timeline
    if args.bvh:
        joint_names(timeline.puppet, args.bvh_names)  # a puppet the table does not cover: before any file
    if args.gltf:
        joint_names(timeline.puppet, args.gltf_names)
    if len(timeline) == 0:
        raise ValueError(f"{args.project}: the timeline has no keys: nothing to export")
    options = {"fps": args.fps, "height_m": args.height_m}
    if args.bvh:
        n = write_bvh(args.bvh, timeline, names=args.bvh_names, **options)
        print(f"wrote {args.bvh} ({n} frames at {args.fps:g} fps)")
    if args.gltf:
        files = write_gltf(args.gltf, timeline, sampling=args.gltf_sampling, embed=not args.gltf_bin,
                           mesh=args.gltf_mesh, names=args.gltf_names, **options)
        print(f"wrote {', '.join(str(f) for f in files)}")
    if args.json:
        n = write_json(args.json, timeline, **options)
        print(f"wrote {args.json} ({n} frames)")
    if args.csv:
        n = write_csv(args.csv, timeline, **options)
        print(f"wrote {args.csv} ({n} frames)")
    return 0
