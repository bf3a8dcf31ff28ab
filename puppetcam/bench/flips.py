"""How many limb clicks take a one-camera first answer to the truth (``python -m puppetcam.bench.flips``).

Each seeded problem: one camera (640x480, f = 600 px, 2-3 figure heights away), a random pose, 0.5 px noise.
The solver's first answer is taken as the animator would see it; then each limb in turn is clicked
(:meth:`puppetcam.solve.flips.LimbFlipper.flip`, forward through its cycle) until its markers lie within
``tolerance`` of the height of the truth's, at most ``n_choices - 1`` clicks; ``clicks_either_way`` counts
each limb's clicks in the shorter direction (click or Shift+click), as an animator who sees the pose would. A problem is *reached* when, after
that, every marker is within the tolerance (in the pelvis frame); a first answer whose torso is the mirror twin
(pelvis, chest and head) cannot be mended by limb clicks and is counted apart.

``picker_clicks`` counts the app's limb picker instead (app/widgets/limb_picker.py: every choice of every limb
drawn as a little figure, one click on a figure sets that limb): from the first answer, each limb whose
markers are off is set to the choice drawn nearest the truth, one click; should the polish not keep it, the
next nearest, one more click each. So it is at most one click per limb that is wrong (<= 4) whenever the
nearest drawing is the right one.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from ..model.kinematics import Skeleton
from ..model.puppet import Puppet
from ..solve import solve
from ..solve.flips import LimbFlipper
from ..synth.problems import make_problem, random_pose

TOLERANCE = 0.05  # every marker within this share of the height: the right configuration (docs/solver.md)


def _limb_error(skel, puppet, pose, truth, rows):
    P = skel.marker_positions(pose.R_local)[list(rows)]
    return float(np.linalg.norm(P - truth[list(rows)], axis=1).max()) / puppet.height_m if rows else 0.0


def _picker_clicks(flipper, skel, puppet, result, truth, tolerance):
    """Clicks with the app's limb picker (every choice of every limb drawn, one click picks one): per limb whose
    markers are off, the choice whose drawing lies nearest the truth first, then the others in order of
    nearness, one click each, until the limb is right. None when some limb cannot be made right."""
    clicks, current = 0, result
    for k, limb in enumerate(flipper.limbs):
        if _limb_error(skel, puppet, current.pose, truth, limb.markers) < tolerance:
            continue
        joints_rows = [(n, m) for n, i in enumerate(limb.joints) for m in limb.markers
                       if puppet.marker_joints[m] == i]
        configs = flipper.configurations(current, k)
        view = current.views[0]
        want = truth @ view.R_cam_from_root.T + view.t_cam_from_root  # the truth's markers in that camera
        order = np.argsort([sum(np.linalg.norm(c[n] - want[m]) for n, m in joints_rows) for c in configs])
        own = flipper.codes(current)[k]
        for code in order:
            if code == own:
                continue
            clicks += 1
            trial = flipper.flip(current, k, to=int(code))
            if _limb_error(skel, puppet, trial.pose, truth, limb.markers) < tolerance:
                current = trial
                break
        else:
            return None
    if _limb_error(skel, puppet, current.pose, truth, range(len(truth))) >= tolerance:
        return None
    return clicks


def run(puppet: Puppet, *, n=60, seed=0, noise_px=0.5, scale=1.0, tolerance=TOLERANCE):
    """Per problem: {"first_right", "torso_right", "reached", "clicks", "limbs_clicked", "flip_ms"}; and a
    summary dict. ``scale`` < 1 draws poses within that share of the joint ranges."""
    skel = Skeleton(puppet)
    rng = np.random.default_rng(seed)
    rigid_rows = [m for m, j in enumerate(puppet.marker_joints) if puppet.rigid_joints()[j]]
    rows = []
    for _ in range(n):
        pr = make_problem(puppet, rng, n_cameras=1, noise_px=noise_px, pose=random_pose(puppet, rng, scale=scale))
        truth = skel.marker_positions(pr.pose.R_local)
        result = solve(puppet, pr.points_px, pr.cameras)
        row = {"first_right": False, "torso_right": False, "reached": False, "clicks": None, "limbs_clicked": 0,
               "clicks_either_way": None, "flip_ms": []}
        if result:
            flipper = LimbFlipper(puppet, pr.points_px, pr.cameras)
            row["first_right"] = _limb_error(skel, puppet, result.pose, truth, range(len(truth))) < tolerance
            row["torso_right"] = _limb_error(skel, puppet, result.pose, truth, rigid_rows) < tolerance
            clicks, either, current = 0, 0, result
            for k, limb in enumerate(flipper.limbs):
                counts = {}
                for back in (False, True):  # forward (a click) and backward (Shift+click) from the same pose
                    n_choices = flipper.choices(current)[k].n_choices
                    tries, trial = 0, current
                    while (_limb_error(skel, puppet, trial.pose, truth, limb.markers) >= tolerance
                           and tries < n_choices - 1):
                        t0 = time.perf_counter()
                        trial = flipper.flip(trial, k, back=back)
                        row["flip_ms"].append(1000.0 * (time.perf_counter() - t0))
                        tries += 1
                    if _limb_error(skel, puppet, trial.pose, truth, limb.markers) < tolerance:
                        counts[back] = (tries, trial)
                if False in counts:  # forward clicks are what the pose goes on from
                    clicks += counts[False][0]
                    row["limbs_clicked"] += counts[False][0] > 0
                    current = counts[False][1]
                either += min(c for c, _ in counts.values()) if counts else 0
            row["clicks_either_way"] = either
            row["picker_clicks"] = _picker_clicks(flipper, skel, puppet, result, truth, tolerance)
            row["reached"] = _limb_error(skel, puppet, current.pose, truth, range(len(truth))) < tolerance
            row["clicks"] = clicks if row["reached"] else None
        rows.append(row)
    reached = [r["clicks"] for r in rows if r["reached"]]
    torso = [r for r in rows if r["torso_right"]]
    ms = [t for r in rows for t in r["flip_ms"]]
    summary = {
        "problems": n, "seed": seed, "noise_px": noise_px, "pose_scale": scale, "tolerance_height": tolerance,
        "first_right": sum(r["first_right"] for r in rows) / n,
        "torso_right": len(torso) / n,
        "reached": len(reached) / n,
        "reached_given_torso_right": (sum(r["reached"] for r in torso) / len(torso)) if torso else None,
        "clicks_median": statistics.median(reached) if reached else None,
        "clicks_mean": statistics.fmean(reached) if reached else None,
        "clicks_worst": max(reached) if reached else None,
        "clicks_either_way_median": statistics.median(e) if (e := [r["clicks_either_way"] for r in rows
                                                                  if r["reached"]]) else None,
        "clicks_either_way_worst": max(e) if e else None,
        "limbs_clicked_worst": max((r["limbs_clicked"] for r in rows if r["reached"]), default=None),
        "picker_reached": sum(r.get("picker_clicks") is not None for r in rows) / n,
        "picker_clicks_median": statistics.median(pk) if (pk := [r["picker_clicks"] for r in rows
                                                                 if r.get("picker_clicks") is not None]) else None,
        "picker_clicks_worst": max(pk) if pk else None,
        "flip_ms_median": statistics.median(ms) if ms else None,
        "flip_ms_p95": float(np.percentile(ms, 95)) if ms else None,
    }
    return rows, summary


def main(argv=None):
    from ..model import default_puppet

    ap = argparse.ArgumentParser(prog="python -m puppetcam.bench.flips", description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=60, help="problems (default 60)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scale", type=float, default=1.0, help="share of the joint ranges poses are drawn from")
    ap.add_argument("--json", help="write the summary and the rows here")
    args = ap.parse_args(argv)
    rows, summary = run(default_puppet(), n=args.n, seed=args.seed, scale=args.scale)
    for k, v in summary.items():
        print(f"{k:28s} {v:.3f}" if isinstance(v, float) else f"{k:28s} {v}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"format": "puppetcam.bench-flips", "version": 1, "summary": summary, "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
