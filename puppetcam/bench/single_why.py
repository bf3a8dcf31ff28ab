"""Why a one-camera ranking misses (``python -m puppetcam.bench.single_why``): every configuration, scored apart.

The same problems as ``puppetcam bench single`` (population, seed and noise as there). For each problem every
per-limb depth combination (up to 4 per limb, 4 limbs) of every torso candidate is polished with the LM solver,
not only the pruned list the solver keeps, and each polished pose is scored apart: image (sum of squared pixel
residuals over twice the noise variance, the Gaussian negative log-likelihood, so a perspective cue the image
really gives counts), pose prior (its negative log-likelihood, nats) and limits
(:func:`puppetcam.solve.init.implausibility`, radians). Columns:

  truth_fit_right     a fit started at the truth ends within 5 % of the height of it: the noise ceiling of the
                      "right" definition (a limb seen side-on has its depth known only to a few %)
  right_in_enumerated some polished combination is right
  solver_first, solver_top4, solver_all   the solver's own ranking (SolverOptions defaults), as the bench counts
  image_tie           the best right combination and the best wrong one differ by less than 1 nat in the image
                      term (their image residuals differ by less than the noise): only the prior and limits
                      can tell them apart
  prior_prefers_wrong image_tie, and prior plus limits score the best wrong combination lower: no ranking from
                      this image and this prior can put the right one first
  four_preferred      at least four distinct wrong combinations (2 % of the height apart, as the solver counts
                      them) fit the image within 1 nat of the best right one and score lower by prior plus
                      limits: no such ranking puts the right one in its top 4
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from ..model.kinematics import Skeleton
from ..model.pose_prior import default_pose_prior
from ..model.puppet import Puppet
from ..solve import SolverOptions, solve
from ..solve import init, single_view
from ..solve.fitter import Fitter
from ..solve.solver import build_problem
from ..synth.problems import make_problem
from .single import POPULATIONS, RIGHT_PCT, hypothesis_errors_pct, population_poses

IMAGE_TIE_NATS = 1.0
_SHARES = ("truth_fit_right", "right_in_enumerated", "solver_first", "solver_top4", "solver_all", "image_tie",
           "prior_prefers_wrong", "four_preferred")


def enumerate_all(puppet: Puppet, pr, options: SolverOptions, noise_px=0.5):
    """Every polished per-limb combination of every torso candidate of problem ``pr``: list of dicts with
    the result (``result``), ``image_nats``, ``prior_nats`` and ``limits_rad``."""
    fitter = Fitter(puppet, build_problem(puppet, pr.points_px, pr.cameras), options)
    skel, problem = fitter.skel, fitter.problem
    prior = default_pose_prior()
    rows = [m for m in skel.core_rows if problem.observed[0, m]]
    candidates = init.view_candidates(skel.rest_markers[rows], problem.uv[0, rows])
    torsos = candidates[:single_view.TORSO_CANDIDATES] if len(rows) > init.MIN_PNP_POINTS else candidates
    out = []
    for R, t, _ in torsos:
        for state in single_view._start_states(fitter, R, t, 10**6):
            o = fitter.fit(state)
            if not np.isfinite(o.cost):
                continue
            r = fitter.result(o, method="enumerated")
            if not r:
                continue
            ssr = float(np.nansum(r.residuals_px ** 2))
            out.append({"result": r, "image_nats": ssr / (2.0 * noise_px ** 2),
                        "prior_nats": float(prior.nll(puppet, r.pose.R_local)[0]),
                        "limits_rad": init.implausibility(skel, r.pose.R_local, r.pose.hinge_angle)})
    return out


def run(puppet: Puppet, population, *, problems=200, seed=0, noise_px=0.5, limit_nats_per_rad=20.0):
    """The figures of the module docstring for one population, and per-problem rows."""
    k = POPULATIONS.index(population)
    poses = population_poses(puppet, population, problems, np.random.default_rng([seed, k]))
    rng = np.random.default_rng(seed + 1000 * k)
    skel = Skeleton(puppet)
    options = SolverOptions()
    h = puppet.height_m
    per = []
    for pose in poses:
        pr = make_problem(puppet, rng, n_cameras=1, noise_px=noise_px, pose=pose)
        result = solve(puppet, pr.points_px, pr.cameras, options=options)
        err = hypothesis_errors_pct(skel, result, pose, h)
        fitter = Fitter(puppet, build_problem(puppet, pr.points_px, pr.cameras), options)
        o = fitter.fit(fitter.state(pose, np.stack([v.R_cam_from_root for v in pr.views]),
                                    np.stack([v.t_cam_from_root for v in pr.views])))
        truth_err = hypothesis_errors_pct(skel, fitter.result(o, method="truth"), pose, h)
        hyps = enumerate_all(puppet, pr, options, noise_px)
        e = np.array([hypothesis_errors_pct(skel, x["result"], pose, h)[0] for x in hyps])
        right = e < RIGHT_PCT
        row = {"truth_fit_right": bool(truth_err[:1].min() < RIGHT_PCT) if len(truth_err) else False,
               "right_in_enumerated": bool(right.any()), "enumerated": len(hyps),
               "solver_first": bool((err[:1] < RIGHT_PCT).any()), "solver_top4": bool((err[:4] < RIGHT_PCT).any()),
               "solver_all": bool((err < RIGHT_PCT).any()), "image_tie": False, "prior_prefers_wrong": False, "four_preferred": False}
        if right.any() and (~right).any():
            img = np.array([x["image_nats"] for x in hyps])
            plaus = np.array([x["prior_nats"] + limit_nats_per_rad * x["limits_rad"] for x in hyps])
            total = img + plaus
            r_best = np.flatnonzero(right)[np.argmin(total[right])]
            w_best = np.flatnonzero(~right)[np.argmin(total[~right])]
            row["image_tie"] = bool(abs(img[r_best] - img[w_best]) < IMAGE_TIE_NATS)
            row["prior_prefers_wrong"] = bool(row["image_tie"] and plaus[w_best] < plaus[r_best])
            tied = [k for k in np.argsort(plaus) if not right[k] and plaus[k] < plaus[r_best]
                    and abs(img[k] - img[r_best]) < IMAGE_TIE_NATS]
            distinct = []
            for k in tied:
                P = skel.marker_positions(hyps[k]["result"].pose.R_local)
                if all(np.abs(P - Q).max() > 0 and np.linalg.norm(P - Q, axis=1).max() > 0.02 * h for Q in distinct):
                    distinct.append(P)
                if len(distinct) == 4:
                    break
            row["four_preferred"] = len(distinct) >= 4
            row["right_minus_wrong"] = {"image_nats": float(img[r_best] - img[w_best]),
                                        "prior_nats": float(hyps[r_best]["prior_nats"] - hyps[w_best]["prior_nats"]),
                                        "limits_rad": float(hyps[r_best]["limits_rad"] - hyps[w_best]["limits_rad"])}
        per.append(row)
    summary = {k: float(np.mean([p[k] for p in per])) for k in _SHARES}
    summary["median_enumerated"] = float(np.median([p["enumerated"] for p in per]))
    d = [p["right_minus_wrong"] for p in per if "right_minus_wrong" in p]
    if d:
        summary["median_right_minus_wrong"] = {k: float(np.median([x[k] for x in d])) for k in d[0]}
    return {"population": population, "problems": problems, "seed": seed, "noise_px": noise_px, **summary}, per


def main(argv=None):
    from ..model import default_puppet

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", "-n", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--population", choices=POPULATIONS, default=POPULATIONS[0])
    parser.add_argument("--json", type=str, default=None)
    args = parser.parse_args(argv)
    summary, per = run(default_puppet(), args.population, problems=args.problems, seed=args.seed)
    for k, v in summary.items():
        share = k in _SHARES
        print(f"{k:<26} {f'{100 * v:.1f}%' if share else v}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"summary": summary, "problems": per}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
