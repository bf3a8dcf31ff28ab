"""``puppetcam calibrate puppet``: measure the puppet and the cameras from recordings of the puppet itself."""

from __future__ import annotations

import argparse
import os
import re
import shutil
import tempfile
from pathlib import Path

PUPPET_HELP = """\
Measure your puppet (bone lengths, where each marker sits on its limb) and your cameras (focal length, and the
rig of several cameras) from the puppet itself: no board. Record it held still in 10 to 30 different poses
(a session recorded with 'puppetcam record', in which each pose is held for a moment, or a shot folder with one
held pose per entry), bending each elbow and knee, raising and swinging each arm and leg, and turning the
figure to show its sides. A bundle adjustment fits everything to all poses at once.

Images fix the puppet's shape, not its size: give its height (--height-cm) or one bone's length measured with a
ruler (--bone l_elbow=5.6cm: the bone ending at that joint, here the upper arm), else the template's height is
kept. Writes into --out: puppet.toml (puppet format version 2), one intrinsics YAML per camera (OpenCV
FileStorage), rig.json for two or more cameras, and selfcal.txt (every estimate with its uncertainty, and which
poses to add for the ones the poses did not fix). Nothing is written when the measurement fails, and files there
are replaced only by complete new ones.
"""

_LENGTH = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(mm|cm|m)\s*$")


def parse_length(text, what):
    """'5.6cm' / '56 mm' / '0.056m' -> metres; ValueError naming ``what`` otherwise (a unit is required)."""
    m = _LENGTH.match(text or "")
    if not m:
        raise ValueError(f"{what}: {text!r} is not a length with a unit (e.g. 5.6cm, 56mm, 0.056m)")
    value = float(m.group(1)) * {"mm": 1e-3, "cm": 1e-2, "m": 1.0}[m.group(2)]
    if not value > 0:
        raise ValueError(f"{what}: the length must be positive, got {text!r}")
    return value


def register(kinds):
    p = kinds.add_parser("puppet", help="measure the puppet and the cameras from poses of the puppet (no board)",
                         description=PUPPET_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("inputs", nargs="+", metavar="SESSION_OR_SHOTS",
                   help="a recorded session folder, a shot folder, or a points file (.json, "
                        "format puppetcam.selfcal-points); several of one kind are pooled")
    p.add_argument("--out", required=True, metavar="DIR", help="folder to write the puppet, intrinsics and rig to")
    p.add_argument("--template", metavar="PUPPET_TOML", help="the puppet's joints and types (default: the bundled "
                                                              "mannequin)")
    scale = p.add_mutually_exclusive_group()
    scale.add_argument("--height-cm", type=float, help="the puppet's standing height in cm")
    scale.add_argument("--bone", metavar="JOINT=LENGTH", help="one bone's length, e.g. l_elbow=5.6cm")
    p.add_argument("--symmetric", action="store_true", help="left and right bones have the same lengths")
    p.add_argument("--k1", action="store_true", help="estimate each camera's radial distortion k1 too")
    p.add_argument("--principal-point", action="store_true", help="estimate each camera's principal point too")
    p.add_argument("--calibration", action="append", default=[], metavar="CAM=YAML",
                   help="a camera's starting intrinsics (default: the recording's, else a 60 degree guess)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_puppet, compiles=True)


def _frame_sets(args, template):
    """(frame-sets, their coverage (None where not known), cameras, camera ids) pooled over the inputs."""
    from ..selfcal.points_file import load_points
    from ..selfcal.sources import from_recording, from_shot_folder, is_shot_folder
    from .options import parse_assignments

    pooled, coverage, cameras, ids = [], [], None, None
    for path in args.inputs:
        p = Path(path)
        if not p.exists():
            raise ValueError(f"{p}: no such session, shot folder or points file")
        if p.is_file():
            sets, covs, cams, cids = load_points(p, template)
        else:
            given = parse_assignments(args.calibration, "--calibration") if args.calibration else {}
            calibrations = list(given.values()) if given else None
            sets, covs, cams, cids = (from_shot_folder if is_shot_folder(p) else from_recording)(
                p, template, calibrations=calibrations)
        if ids is not None and tuple(cids) != tuple(ids):
            raise ValueError(f"{p}: its cameras {', '.join(cids)} differ from the first input's {', '.join(ids)}")
        cameras, ids = cameras or cams, cids
        pooled += sets
        coverage += covs
    return pooled, coverage, cameras, ids


def _puppet(args):
    from ..calibration.rig_file import RigCalibration, RigCamera, save_rig
    from ..calibration.yaml_io import save_intrinsics
    from ..model.puppet import default_puppet_path, load_puppet
    from ..model.puppet_writer import save_puppet
    from ..progress import Progress
    from ..selfcal import PuppetCalibrator, SelfcalOptions
    from ..selfcal.options import check_scale

    template = load_puppet(args.template or default_puppet_path())
    bone = None
    if args.bone:
        name, _, length = args.bone.partition("=")
        if not name or not length:
            raise ValueError(f"--bone must be JOINT=LENGTH (e.g. l_elbow=5.6cm), got {args.bone!r}")
        bone = (name.strip(), parse_length(length, f"--bone {name}"))
    height = None
    if args.height_cm is not None:
        if not args.height_cm > 0:
            raise ValueError(f"--height-cm must be positive, got {args.height_cm:g}")
        height = args.height_cm / 100.0
    options = SelfcalOptions(symmetric=args.symmetric, principal_point=args.principal_point, k1=args.k1,
                             height_m=height, bone=bone)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    check_scale(template, options)  # before the (slow) detection
    frame_sets, coverage, cameras, ids = _frame_sets(args, template)
    cal = PuppetCalibrator(template, cameras, options)
    with Progress(len(frame_sets), desc="solving each pose", disable=args.quiet) as bar:
        for f, cov in zip(frame_sets, coverage):
            cal.add(f, cov)
            bar.update(1)
    # iterations of every fit in turn: how many the estimate runs, and each for how long, is not known ahead
    with Progress(None, desc="bundle adjustment, iterations", disable=args.quiet) as bar:
        result = cal.estimate(progress=lambda stage, it, cost: bar.update(1, postfix=f"{stage}, cost {cost:.4g}"))
    # everything is computed: write into a temporary folder beside the target, then move the files in
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".selfcal-", dir=out))
    try:
        names = ["puppet.toml"]
        save_puppet(result.puppet, tmp / "puppet.toml")
        for cid, cam, std in zip(ids, result.cameras, result.focal_std_px):
            save_intrinsics(tmp / f"{cid}.yaml", cam, camera_name=f"{cid} (measured from the puppet, focal "
                                                                  f"+-{std:.2g} px)", views=result.n_pose_sets)
            names.append(f"{cid}.yaml")
        if len(ids) > 1:
            rig = RigCalibration(reference=ids[0], cameras=tuple(
                RigCamera(camera_id=cid, R_cam_from_rig=result.R_rig[c], t_cam_from_rig=result.t_rig[c],
                          intrinsics=result.cameras[c]) for c, cid in enumerate(ids)),
                rms_px=result.rms_px, sets=result.n_pose_sets)
            save_rig(tmp / "rig.json", rig)
            names.append("rig.json")
        (tmp / "selfcal.txt").write_text(result.summary() + "\n")
        names.append("selfcal.txt")
        for name in names:
            os.replace(tmp / name, out / name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(result.summary())
    print(f"wrote {', '.join(str(out / n) for n in names)}")
    return 0
