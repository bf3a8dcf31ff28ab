"""``puppetcam bench solver``: accuracy and speed of the pose solver on seeded synthetic problems.

All methods run on the same problems in the same process:
  cold        puppetcam from nothing (torso PnP, triangulation, analytic limbs, LM polish)
  warm        puppetcam from the truth perturbed (5 deg per joint, 2 deg and 3 % of height per view)
  paper       the paper's plain method: LM from the rest pose facing each camera
  scipy_cold  scipy.optimize.least_squares(method="lm"), finite-difference Jacobian, from the paper's start
  scipy_warm  the same from the warm start
  truth       puppetcam LM started at the exact truth: the error the noise alone leaves (the floor)
Success: mean 3D joint error, in the figure's own pelvis frame, below 1 % of the figure's height.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import least_squares

from ..model.kinematics import Skeleton, rest_pose
from ..model.puppet import Puppet
from ..progress import Progress
from ..solve import SolverOptions, build_problem, skeleton, solve
from ..solve import init as cold
from ..solve.residuals import residual_vector
from ..solve.state import State, retract
from ..synth.problems import make_problem, perturb

METHODS = ("cold", "warm", "paper", "scipy_cold", "scipy_warm", "truth")
SUCCESS_PCT = 1.0


@dataclass(frozen=True)
class BenchConfig:
    problems: int = 500
    seed: int = 0
    cameras: int = 2
    noise_px: float = 0.5
    missing: float = 0.0
    width: int = 640
    height: int = 480
    focal_px: float = 600.0
    elevation_deg: float = 20.0
    distance_heights: tuple = (2.0, 3.0)
    scipy: bool = True


def _scipy_lm(puppet, problem_px, cameras, pose, views):
    """scipy's MINPACK LM with its default finite-difference Jacobian on puppetcam's residual function."""
    skel = skeleton(puppet)
    problem = build_problem(puppet, problem_px, cameras)
    start = State.from_pose(pose, np.stack([v.R_cam_from_root for v in views]),
                            np.stack([v.t_cam_from_root for v in views]))
    m = problem.obs_camera.size

    def fun(x):
        res = residual_vector(skel, problem, retract(skel, start, x))
        return np.full(2 * m, 1e3) if res is None else res

    n = skel.n_internal + 6 * problem.n_blocks
    out = least_squares(fun, np.zeros(n), method="lm")
    return retract(skel, start, out.x), out.nfev


def _error_pct(skel: Skeleton, puppet: Puppet, R_local, truth_P):
    P = skel.marker_positions(R_local)
    return float(np.linalg.norm(P - truth_P, axis=1).mean() / puppet.height_m * 100.0)


def run(puppet: Puppet, config: BenchConfig, *, progress=True):
    """Run every method on ``config.problems`` seeded problems; returns the JSON-ready report."""
    rng = np.random.default_rng(config.seed)
    skel = skeleton(puppet)
    P_rest = skel.marker_positions(rest_pose(puppet).R_local)
    warm_opts = SolverOptions(cold_fallback=False)
    rows = {m: {"ms": [], "err": [], "it": []} for m in METHODS}
    separation = []
    methods = [m for m in METHODS if config.scipy or not m.startswith("scipy")]
    # compile and warm caches outside the timings
    warmup = make_problem(puppet, np.random.default_rng(12345), n_cameras=config.cameras)
    solve(puppet, warmup.points_px, warmup.cameras)
    with Progress(config.problems, desc="solver bench") as bar:
        bar.enabled = bar.enabled and progress
        for _ in range(config.problems):
            pr = make_problem(puppet, rng, n_cameras=config.cameras, noise_px=config.noise_px,
                              missing=config.missing, width=config.width, height=config.height,
                              focal_px=config.focal_px, elevation_deg=config.elevation_deg,
                              distance_heights=config.distance_heights)
            start = perturb(puppet, pr, rng)
            truth_P = skel.marker_positions(pr.pose.R_local)
            separation.append(pr.separation_deg() if config.cameras >= 2 else math.nan)
            for method in methods:
                t0 = time.perf_counter()
                if method == "cold":
                    r = solve(puppet, pr.points_px, pr.cameras)
                elif method == "warm":
                    r = solve(puppet, pr.points_px, pr.cameras, start=start, options=warm_opts)
                elif method == "truth":
                    r = solve(puppet, pr.points_px, pr.cameras, start=(pr.pose, pr.views), options=warm_opts)
                elif method == "paper":
                    r = solve(puppet, pr.points_px, pr.cameras, start="neutral")
                else:
                    if method == "scipy_warm":
                        pose, views = start
                    else:
                        problem = build_problem(puppet, pr.points_px, pr.cameras)
                        R, t = cold.neutral_views(problem.uv, problem.observed, P_rest)
                        pose = rest_pose(puppet)
                        views = [type(pr.views[0])(R[c], t[c]) for c in range(len(R))]
                    state, nfev = _scipy_lm(puppet, pr.points_px, pr.cameras, pose, views)
                ms = (time.perf_counter() - t0) * 1e3
                if method.startswith("scipy"):
                    err, it = _error_pct(skel, puppet, state.R_local, truth_P), nfev
                else:
                    err = _error_pct(skel, puppet, r.pose.R_local, truth_P) if r.pose is not None else math.inf
                    it = r.iterations
                rows[method]["ms"].append(ms)
                rows[method]["err"].append(err)
                rows[method]["it"].append(it)
            bar.update(1)
    sep = np.array(separation)
    mid = (sep >= 30.0) & (sep <= 150.0)
    report = {"config": {**asdict(config), "puppet": puppet.name, "success_threshold_pct_height": SUCCESS_PCT}}
    for method in methods:
        ms = np.array(rows[method]["ms"])
        err = np.array(rows[method]["err"])
        it = np.array(rows[method]["it"], dtype=float)
        ok = err < SUCCESS_PCT
        entry = {
            "success_rate": float(ok.mean()),
            "success_rate_30_150": float(ok[mid].mean()) if mid.any() else None,
            "median_ms": float(np.median(ms)),
            "p95_ms": float(np.percentile(ms, 95)),
            "median_iterations": float(np.median(it)),
            "median_error_pct_height": float(np.median(err)),
            "p95_error_pct_height": float(np.percentile(err, 95)),
        }
        if method.startswith("scipy"):
            entry["iterations_are"] = "residual evaluations (nfev), finite differences included"
        report[method] = entry
    paper_it = np.array(rows["paper"]["it"])[np.array(rows["paper"]["err"]) < SUCCESS_PCT]
    report["paper_iterations_when_converged"] = (
        {"min": int(paper_it.min()), "median": float(np.median(paper_it)), "p95": float(np.percentile(paper_it, 95)),
         "max": int(paper_it.max()), "count": int(paper_it.size)} if paper_it.size else None)
    if config.scipy:
        report["speedup_vs_scipy"] = {
            "cold_vs_scipy_cold": report["scipy_cold"]["median_ms"] / report["cold"]["median_ms"],
            "warm_vs_scipy_warm": report["scipy_warm"]["median_ms"] / report["warm"]["median_ms"],
            "cold_vs_scipy_warm": report["scipy_warm"]["median_ms"] / report["cold"]["median_ms"],
        }
    return report


def format_table(report):
    """The report as a fixed-width text table."""
    head = f"{'method':<11} {'success':>8} {'30-150':>8} {'median ms':>10} {'p95 ms':>8} {'iters':>7} " \
           f"{'med err %h':>10} {'p95 err %h':>10}"
    lines = [head, "-" * len(head)]
    for method in METHODS:
        r = report.get(method)
        if r is None:
            continue
        mid = "-" if r["success_rate_30_150"] is None else f"{100 * r['success_rate_30_150']:.1f}%"
        lines.append(f"{method:<11} {100 * r['success_rate']:>7.1f}% {mid:>8} {r['median_ms']:>10.3f} "
                     f"{r['p95_ms']:>8.3f} {r['median_iterations']:>7.0f} {r['median_error_pct_height']:>10.3f} "
                     f"{r['p95_error_pct_height']:>10.3f}")
    p = report.get("paper_iterations_when_converged")
    if p:
        lines.append(f"paper method, iterations when it converged: min {p['min']}, median {p['median']:.0f}, "
                     f"p95 {p['p95']:.0f}, max {p['max']} ({p['count']} problems)")
    s = report.get("speedup_vs_scipy")
    if s:
        lines.append(f"median speed-up: cold vs scipy_cold {s['cold_vs_scipy_cold']:.1f}x, "
                     f"warm vs scipy_warm {s['warm_vs_scipy_warm']:.1f}x, cold vs scipy_warm {s['cold_vs_scipy_warm']:.1f}x")
    lines.append("(scipy iterations are residual evaluations; errors are mean 3D joint error in % of figure height)")
    return "\n".join(lines)
