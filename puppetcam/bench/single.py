"""``puppetcam bench single``: one camera, one shot, and how often the right configuration is offered.

Problems: one camera at a random azimuth and an elevation within +-20 degrees, 2-3 figure heights away,
640x480, f = 600 px, 0.5 px Gaussian noise on every marker. Poses from two populations:
  held_out_real  frames of the held-out real-motion clips (:data:`puppetcam.synth.prior_clips.HELD_OUT`:
                 the DeepMimic kick, punch and walk bundled with the package) retargeted onto the puppet
  uniform        :func:`puppetcam.synth.problems.random_pose`, every DOF uniform within its limits
each solved with and without the pose prior (:mod:`puppetcam.model.pose_prior`), the same problems both ways.

A hypothesis is *right* when every marker lies within :data:`RIGHT_PCT` (5 %) of the figure's height of the
truth, both in the root (pelvis) frame, so the root is aligned and the view does not count (the definition
the figures in docs/solver.md always used; the report also gives the 2 % figures, ``*_2pct``). Columns:
  ranked_first_right   the first hypothesis is right
  right_in_top4        one of the first four is right
  right_in_all         one of all returned hypotheses (at most SolverOptions.n_hypotheses = 8) is right
  median_ms, p95_ms    wall time of the whole one-camera solve
``flips_to_right`` (clicks of per-limb flips from the first answer to the right one) needs the per-limb flips
of issue 13 part 3 and is not measured here yet.
"""

from __future__ import annotations

import time

import numpy as np

from ..model.kinematics import Skeleton
from ..model.pose_prior import default_pose_prior
from ..model.puppet import Puppet
from ..progress import Progress
from ..solve import SolverOptions, solve
from ..synth import prior_clips
from ..synth.problems import make_problem, random_pose

RIGHT_PCT = 5.0
STRICT_PCT = 2.0
POPULATIONS = ("held_out_real", "uniform")


def hypothesis_errors_pct(skel: Skeleton, result, truth_pose, height_m):
    """Per hypothesis, the largest marker distance from the truth in the root frame, % of the height:
    ndarray, shape (H,) (empty when the solve failed)."""
    truth = skel.marker_positions(truth_pose.R_local)
    hyps = result.hypotheses or ((result,) if result else ())
    return np.array([np.linalg.norm(skel.marker_positions(h.pose.R_local) - truth, axis=1).max() / height_m * 100
                     for h in hyps])


def run_population(puppet: Puppet, poses, prior, *, seed=0, noise_px=0.5, progress=False, desc="single"):
    """Solve one-camera problems of ``poses`` (list of Pose) with ``prior`` (a PosePrior, or False for none);
    the cameras and noise come from ``seed``, so two calls with the same poses and seed see the same images.
    Returns the row of the table (see the module docstring)."""
    rng = np.random.default_rng(seed)
    skel = Skeleton(puppet)
    options = SolverOptions(pose_prior=prior)
    first, top4, every, first2, top42, every2, ms, count = [], [], [], [], [], [], [], []
    with Progress(len(poses), desc=desc) as bar:
        bar.enabled = bar.enabled and progress
        for pose in poses:
            pr = make_problem(puppet, rng, n_cameras=1, noise_px=noise_px, pose=pose)
            t0 = time.perf_counter()
            result = solve(puppet, pr.points_px, pr.cameras, options=options)
            ms.append((time.perf_counter() - t0) * 1e3)
            err = hypothesis_errors_pct(skel, result, pose, puppet.height_m)
            for limit, f, t, a in ((RIGHT_PCT, first, top4, every), (STRICT_PCT, first2, top42, every2)):
                ok = err < limit
                f.append(bool(ok[:1].any()))
                t.append(bool(ok[:4].any()))
                a.append(bool(ok.any()))
            count.append(len(err))
            bar.update(1)
    return {"problems": len(poses), "ranked_first_right": float(np.mean(first)), "right_in_top4": float(np.mean(top4)),
            "right_in_all": float(np.mean(every)), "ranked_first_right_2pct": float(np.mean(first2)),
            "right_in_top4_2pct": float(np.mean(top42)), "right_in_all_2pct": float(np.mean(every2)),
            "median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95)),
            "median_hypotheses": float(np.median(count))}


def population_poses(puppet: Puppet, population, n, rng):
    """``n`` poses of a population (see the module docstring): list of Pose."""
    if population == "held_out_real":
        frames = prior_clips.poses_of(prior_clips.held_out_motions(puppet))
        return [frames[i] for i in rng.choice(len(frames), size=n, replace=n > len(frames))]
    if population == "uniform":
        return [random_pose(puppet, rng) for _ in range(n)]
    raise ValueError(f"population must be one of {', '.join(POPULATIONS)}, got {population!r}")


def run(puppet: Puppet, *, problems=200, seed=0, noise_px=0.5, prior=None, progress=True):
    """Both populations, with and without the prior (default: the bundled one); the JSON-ready report."""
    prior = default_pose_prior() if prior is None else prior
    prior.check_puppet(puppet)
    # compile and warm caches outside the timings
    warm = make_problem(puppet, np.random.default_rng(12345), n_cameras=1)
    solve(puppet, warm.points_px, warm.cameras)
    rows = []
    for k, population in enumerate(POPULATIONS):
        poses = population_poses(puppet, population, problems, np.random.default_rng([seed, k]))
        for with_prior in (False, True):
            row = run_population(puppet, poses, prior if with_prior else False, seed=seed + 1000 * k,
                                 noise_px=noise_px, progress=progress, desc=f"{population} prior={with_prior}")
            rows.append({"population": population, "prior": with_prior, **row})
    return {"config": {"problems": problems, "seed": seed, "noise_px": noise_px, "width": 640, "height": 480,
                       "focal_px": 600.0, "elevation_deg": 20.0, "distance_heights": [2.0, 3.0],
                       "puppet": puppet.name, "right_pct_height": RIGHT_PCT, "strict_pct_height": STRICT_PCT,
                       "held_out_clips": list(prior_clips.HELD_OUT), "prior_source": prior.source,
                       "prior_ranking_weight_px": prior.ranking_weight_px},
            "rows": rows,
            "flips_to_right": None,
            "flips_to_right_note": "needs the per-limb flips of issue 13 part 3 (puppetcam.solve.flips)"}


def format_table(report):
    """The report as a fixed-width text table."""
    head = (f"{'population':<14} {'prior':<5} {'first':>7} {'top4':>7} {'all':>7} {'first2%':>8} {'top4 2%':>8} "
            f"{'median ms':>10} {'p95 ms':>8}")
    lines = [head, "-" * len(head)]
    for r in report["rows"]:
        lines.append(f"{r['population']:<14} {'yes' if r['prior'] else 'no':<5} {100 * r['ranked_first_right']:>6.1f}% "
                     f"{100 * r['right_in_top4']:>6.1f}% {100 * r['right_in_all']:>6.1f}% "
                     f"{100 * r['ranked_first_right_2pct']:>7.1f}% {100 * r['right_in_top4_2pct']:>7.1f}% "
                     f"{r['median_ms']:>10.2f} {r['p95_ms']:>8.2f}")
    c = report["config"]
    lines.append(f"(right: every marker within {c['right_pct_height']:g}% of the height of the truth in the pelvis "
                 f"frame; 2% columns with {c['strict_pct_height']:g}%; {c['problems']} problems per population, "
                 f"held-out clips {', '.join(c['held_out_clips'])}; flips_to_right not measured: "
                 f"{report['flips_to_right_note']})")
    return "\n".join(lines)
