"""``puppetcam solve``: fit the puppet to one frame-set's marker points, the way the paper's experiments ran."""

from __future__ import annotations

import argparse
import math

import numpy as np

from ..fileio import atomic_write_json


def register(sub):
    p = sub.add_parser(
        "solve", help="fit the puppet to marker points from a problem file (or a random one)",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Solves one frame-set and prints the fit (RMS, iterations, each joint's angles and "
                    "uncertainty) and, when the file holds the true pose, the 3D error. A problem file is JSON "
                    "with \"format\": \"puppetcam.problem\": the pose, each camera's intrinsics and view, and "
                    "the measured points (see docs/solver.md). Without --problem a seeded random one is made.")
    p.add_argument("--problem", metavar="FILE", help="problem file to solve")
    p.add_argument("--seed", type=int, default=0, help="seed of the random problem (without --problem)")
    p.add_argument("--cameras", type=int, default=2, help="cameras of the random problem")
    p.add_argument("--noise-px", type=float, default=0.5, help="pixel noise of the random problem")
    p.add_argument("--save-problem", metavar="FILE", help="write the (random) problem to this file")
    p.add_argument("--method", choices=["cold", "neutral"], default="cold",
                   help="cold: puppetcam's start; neutral: the paper's plain start from the rest pose")
    p.add_argument("--huber-px", type=float, default=None, help="robust loss threshold in pixels")
    p.add_argument("--puppet", metavar="FILE", default=None, help="puppet definition (default: the mannequin)")
    p.add_argument("--json", metavar="FILE", help="write the result as JSON here")
    p.set_defaults(func=_run, compiles=True)


def _run(args):
    from ..model import Skeleton, angles_from_pose, default_puppet_path, load_puppet
    from ..solve import SolverOptions, solve
    from ..synth.problems import load_problem, make_problem, save_problem

    puppet = load_puppet(args.puppet or default_puppet_path())
    if args.problem:
        problem = load_problem(args.problem, puppet)
    else:
        if args.cameras < 1:
            raise ValueError(f"--cameras must be at least 1, got {args.cameras}")
        problem = make_problem(puppet, np.random.default_rng(args.seed), n_cameras=args.cameras,
                               noise_px=args.noise_px)
    if args.save_problem:
        save_problem(args.save_problem, puppet, problem)
        print(f"wrote {args.save_problem}")
    result = solve(puppet, problem.points_px, problem.cameras, start="neutral" if args.method == "neutral" else None,
                   options=SolverOptions(huber_px=args.huber_px))
    print(f"{'ok' if result else 'FAILED'}: {result.message}")
    print(f"RMS {result.rms_px:.3f} px over {result.n_observations} marker observations, "
          f"{result.iterations} iterations ({result.method})")
    if result.pose is None:
        return 1
    sk = Skeleton(puppet)
    err = np.linalg.norm(sk.marker_positions(result.pose.R_local) - sk.marker_positions(problem.pose.R_local), axis=1)
    fit = np.degrees(angles_from_pose(puppet, result.pose))
    true = np.degrees(angles_from_pose(puppet, problem.pose))
    print(f"\n{'joint':<12} {'fitted angles (deg)':<26} {'true angles (deg)':<26} {'+- deg':>7}")
    k = 0
    for i, j in enumerate(puppet.joints):
        if j.n_dof:
            a, b = fit[k:k + j.n_dof], true[k:k + j.n_dof]
            print(f"{j.name:<12} {' '.join(f'{x:7.1f}' for x in a):<26} {' '.join(f'{x:7.1f}' for x in b):<26} "
                  f"{result.joint_std_deg[i]:7.2f}")
            k += j.n_dof
    print(f"\nmean 3D joint error {100 * err.mean() / puppet.height_m:.3f} % of the figure's height "
          f"({1000 * err.mean():.2f} mm)")
    if len(result.hypotheses) > 1:
        print(f"{len(result.hypotheses)} one-camera hypotheses; errors of each: " + ", ".join(
            f"{100 * np.linalg.norm(sk.marker_positions(h.pose.R_local) - sk.marker_positions(problem.pose.R_local), axis=1).mean() / puppet.height_m:.1f}%"
            for h in result.hypotheses))
    if args.json:
        doc = {"format": "puppetcam.solve_result", "version": 1, "success": bool(result),
               "message": result.message, "rms_px": result.rms_px, "iterations": result.iterations,
               "angles_deg": fit.tolist(), "joint_std_deg": result.joint_std_deg.tolist(),
               "mean_joint_error_pct_height": float(100 * err.mean() / puppet.height_m),
               "residuals_px": result.residuals_px.tolist()}
        atomic_write_json(args.json, _json_ready(doc))  # replaces a symlink itself, never the file it points to
        print(f"wrote {args.json}")
    return 0 if result else 1


def _json_ready(value):
    """``value`` with every NaN or infinity replaced by null (JSON has neither)."""
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
