"""Options shared by several subcommands (not a subcommand itself)."""

from __future__ import annotations

import re

from ..calibration.board import BoardSpec, aruco_dictionary_names, load_board_json
from ..export.names import CONVENTIONS


def parse_assignments(values, option, allowed=None):
    """``["cam0=a.yaml", "cam1=b.yaml"]`` -> ``{"cam0": "a.yaml", "cam1": "b.yaml"}``; ValueError naming the
    option for a malformed entry, a repeated key or a key not in ``allowed``."""
    out = {}
    for value in values or []:
        key, sep, rest = value.partition("=")
        if not sep or not key or not rest:
            raise ValueError(f"{option} expects CAM=VALUE (e.g. cam0=calib/cam0.yaml), got {value!r}")
        if key in out:
            raise ValueError(f"{option} given twice for {key}")
        if allowed is not None and key not in allowed:
            raise ValueError(f"{option}: unknown camera {key!r}; cameras are {', '.join(allowed)}")
        out[key] = rest
    return out


def parse_squares(text):
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text or "")
    if not m:
        raise ValueError(f"--squares expects COLUMNSxROWS such as 7x5, got {text!r}")
    return int(m.group(1)), int(m.group(2))


def add_board_arguments(parser, *, with_file=True):
    defaults = BoardSpec()
    g = parser.add_argument_group("board (use the same values the board was printed with)")
    if with_file:
        g.add_argument("--board", metavar="BOARD_JSON",
                       help="board description written by 'puppetcam calibrate board' (overrides the options below)")
    g.add_argument("--kind", choices=["charuco", "chessboard"], default=defaults.kind,
                   help=f"board type (default {defaults.kind})")
    g.add_argument("--squares", default=f"{defaults.squares_x}x{defaults.squares_y}", metavar="COLSxROWS",
                   help=f"squares across x down (default {defaults.squares_x}x{defaults.squares_y})")
    g.add_argument("--square-mm", type=float, default=defaults.square_m * 1000,
                   help=f"side of a square in mm as printed (default {defaults.square_m * 1000:g})")
    g.add_argument("--marker-mm", type=float, default=defaults.marker_m * 1000,
                   help=f"side of a ChArUco marker in mm (default {defaults.marker_m * 1000:g})")
    g.add_argument("--dictionary", default=defaults.dictionary, metavar="DICT", choices=aruco_dictionary_names(),
                   help=f"ArUco dictionary of a ChArUco board (default {defaults.dictionary}; others: "
                        "DICT_4X4_50, DICT_6X6_250, DICT_APRILTAG_36h11, ...)")
    g.add_argument("--legacy", action="store_true",
                   help="ChArUco layout of OpenCV < 4.6 and calib.io boards (matters for an even number of rows)")


def board_from_args(args):
    if getattr(args, "board", None):
        return load_board_json(args.board)
    cols, rows = parse_squares(args.squares)
    return BoardSpec(kind=args.kind, squares_x=cols, squares_y=rows, square_m=args.square_mm / 1000.0,
                     marker_m=args.marker_mm / 1000.0, dictionary=args.dictionary, legacy=args.legacy)


def add_bvh_names_argument(parser):
    """``--bvh-names``: the naming convention of the BVH's joints (puppetcam.export.names)."""
    parser.add_argument("--bvh-names", choices=list(CONVENTIONS), default="puppet",
                        help="joint names in the BVH: the puppet's own, Mixamo's (Hips, LeftArm, ...) or Mixamo's "
                             "with the mixamorig: prefix of its downloaded rigs (docs/export.md)")


def add_replay_arguments(parser):
    """The options of a replay that ``puppetcam replay`` and ``puppetcam batch`` share (``--keys``, ``--nth``,
    ``--calibration``, ``--colours``, ``--puppet``, ``--overlay``, ``--fps``, ``--height-m``, ``--bvh-names``);
    :func:`replay_options` reads them back."""
    parser.add_argument("--keys", choices=["holds", "every", "nth"], default="holds", help="which frames become keys")
    parser.add_argument("--nth", type=int, default=10, help="with --keys nth: every this many frames")
    parser.add_argument("--calibration", action="append", metavar="YAML",
                        help="intrinsics YAML per camera, in order (default: the session's, else a 60 degree FOV "
                             "guess)")
    parser.add_argument("--colours", action="append", metavar="PROFILE",
                        help="marker colour profile ('puppetcam colours learn'): once for every camera, or once per "
                             "camera in camera order (cameras see hues differently); default: the puppet's colours")
    parser.add_argument("--puppet", metavar="FILE",
                        help="puppet definition (default: the session's own puppet.toml if it carries one, else the "
                             "bundled mannequin)")
    parser.add_argument("--overlay", action="store_true", help="also write overlay videos and pictures of the fit")
    parser.add_argument("--fps", type=float, default=30.0, help="frame rate of the exported animation")
    parser.add_argument("--height-m", type=float, default=None, help="export scale: the character's standing height")
    add_bvh_names_argument(parser)


def replay_options(args):
    """The checked :class:`~puppetcam.batch.ReplayOptions` of :func:`add_replay_arguments`' options (ValueError
    naming the option)."""
    from ..batch.spec import ReplayOptions

    return ReplayOptions(keys=args.keys, nth=args.nth, calibrations=tuple(args.calibration) if args.calibration
                         else None, colours=tuple(args.colours) if args.colours else None, puppet=args.puppet,
                         overlay=args.overlay, fps=args.fps, height_m=args.height_m,
                         bvh_names=args.bvh_names).check()
