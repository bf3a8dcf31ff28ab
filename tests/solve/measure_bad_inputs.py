"""Measure: corrupt inputs to the solver and the tracker. Does anything but a ValueError escape ``solve``, does
``Tracker.step`` ever raise, and does a successful result ever hold a NaN?

    python tests/solve/measure_bad_inputs.py --cases 400

Each case is a seeded two-camera problem with one corruption: markers at one pixel (or nearly), in a line, at
1e200 px, infinite or NaN in places, duplicated, only the torso, one marker, huge or tiny focal lengths, huge
distortion, a wrong number of cameras. ``solve`` may refuse an input with a ValueError naming it (bad input) or
return a falsy result (a failed fit); the tracker must never raise for a frame.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def _corrupt(kind, pts, cams, rng, puppet):
    from puppetcam.model.camera import Intrinsics

    pts = pts.copy()
    cams = list(cams)
    if kind == "one pixel":
        pts[:] = (320.0, 240.0)
    elif kind == "nearly one pixel":
        pts[:] = (320.0, 240.0) + rng.normal(0, 1e-9, pts.shape)
    elif kind == "a line":
        pts[..., 1] = 240.0
    elif kind == "far away":
        pts[rng.integers(2), rng.integers(pts.shape[1])] = (1e200, 5.0)
    elif kind == "infinite":
        pts[rng.integers(2), rng.integers(pts.shape[1]), rng.integers(2)] = np.inf
    elif kind == "NaN in places":
        pts[rng.random(pts.shape[:2]) < 0.5] = np.nan
    elif kind == "duplicated":
        pts[:, 1:] = pts[:, :1]
    elif kind == "only the torso":
        rigid = puppet.rigid_joints()
        limbs = [m for m, i in enumerate(puppet.marker_joints) if not rigid[i]]
        pts[:, limbs] = np.nan
    elif kind == "one marker":
        keep = rng.integers(pts.shape[1])
        pts[:, np.arange(pts.shape[1]) != keep] = np.nan
    elif kind == "huge focal":
        K = np.array(cams[0].K)
        K[0, 0] = K[1, 1] = 10.0 ** rng.uniform(6.5, 12)
        cams[0] = Intrinsics(K, cams[0].dist, cams[0].width, cams[0].height)
    elif kind == "tiny focal":
        K = np.array(cams[0].K)
        K[0, 0] = K[1, 1] = 10.0 ** rng.uniform(-6, -1)
        cams[0] = Intrinsics(K, cams[0].dist, cams[0].width, cams[0].height)
    elif kind == "huge distortion":
        cams[0] = Intrinsics(cams[0].K, np.array([10.0 ** rng.uniform(3.5, 8), 0, 0, 0, 0]), cams[0].width,
                             cams[0].height)
    elif kind == "strong distortion":
        cams[0] = Intrinsics(cams[0].K, np.array([rng.uniform(-900, 900), rng.uniform(-900, 900), 0, 0, 0]),
                             cams[0].width, cams[0].height)
    elif kind == "wrong camera count":
        cams = cams[:1]
    return pts, cams


KINDS = ("one pixel", "nearly one pixel", "a line", "far away", "infinite", "NaN in places", "duplicated",
         "only the torso", "one marker", "huge focal", "tiny focal", "huge distortion", "strong distortion",
         "wrong camera count")


def _nan_in(result):
    fields = [result.rms_px, result.param_std, result.joint_std_deg, result.joint_std_mm]
    fields += [v.R_cam_from_root for v in result.views if v is not None]
    fields += [v.t_cam_from_root for v in result.views if v is not None]
    return any(not np.all(np.isfinite(np.asarray(f, float))) for f in fields)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=400)
    args = parser.parse_args(argv)
    from puppetcam.markers import MarkerDetector, default_profile
    from puppetcam.model import default_puppet
    from puppetcam.pipeline import Tracker
    from puppetcam.solve import solve
    from puppetcam.synth.problems import make_problem

    puppet = default_puppet()
    rng = np.random.default_rng(0)
    counts = {"refused (ValueError)": 0, "failed fit": 0, "solved": 0, "other exception": 0, "NaN in a result": 0,
              "tracker raised": 0}
    detector = MarkerDetector(default_profile(puppet), puppet.marker_names)
    for n in range(args.cases):
        kind = KINDS[n % len(KINDS)]
        problem = make_problem(puppet, rng, n_cameras=2)
        try:
            pts, cams = _corrupt(kind, problem.points_px, problem.cameras, rng, puppet)
        except ValueError:
            counts["refused (ValueError)"] += 1  # the camera itself refused the values
            continue
        try:
            result = solve(puppet, pts, cams)
        except ValueError:
            counts["refused (ValueError)"] += 1
        except Exception as exc:  # noqa: BLE001 - this is what the measurement looks for
            counts["other exception"] += 1
            print(f"case {n} ({kind}): {type(exc).__name__}: {exc}", file=sys.stderr)
        else:
            counts["solved" if result else "failed fit"] += 1
            if result and _nan_in(result):
                counts["NaN in a result"] += 1
                print(f"case {n} ({kind}): NaN in a successful result", file=sys.stderr)
        if len(cams) == 2:  # the tracker, fed images of these cameras' sizes with nothing in them
            try:
                tracker = Tracker(puppet, cams, detector)
                tracker.step([np.zeros((c.height, c.width, 3), np.uint8) for c in cams])
                tracker.step([np.full((7, 9, 3), 255, np.uint8), None])
            except Exception as exc:  # noqa: BLE001
                counts["tracker raised"] += 1
                print(f"case {n} ({kind}): the tracker raised {type(exc).__name__}: {exc}", file=sys.stderr)
    print(", ".join(f"{k} {v}" for k, v in counts.items()))
    return 1 if counts["other exception"] or counts["NaN in a result"] or counts["tracker raised"] else 0


if __name__ == "__main__":
    sys.exit(main())
