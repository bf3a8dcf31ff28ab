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
  flips_to_right       median limb clicks (:meth:`puppetcam.solve.flips.LimbFlipper.flip`, forward through
                       each limb's cycle, as ``puppetcam.bench.flips`` counts them) from the first answer to a
                       right pose, over the problems where clicks reach one; ``flips_reached`` is their share
                       (a first answer with the torso's mirror twin cannot be mended by limb clicks)

A second table: held-out real poses again, one camera, one limb's end marker (wrist or ankle) hidden, solved
with the pose prior as a term inside the LM fit off and at :data:`PRIOR_TERM_WEIGHT_PX`
(``SolverOptions.pose_prior_weight_px``): ranked first right, right in the top 4 and the hidden marker's median
error in the first answer (:func:`run_hidden_end`). Why the ranking misses: ``python -m puppetcam.bench.single_why``.
"""

from __future__ import annotations

import time

import numpy as np

from ..model.kinematics import Skeleton
from ..model.pose_prior import default_pose_prior
from ..model.puppet import Puppet
from ..progress import Progress
from ..solve import SolverOptions, solve
from ..solve.flips import LimbFlipper
from ..synth import prior_clips
from ..synth.problems import make_problem, random_pose

PRIOR_TERM_WEIGHT_PX = 0.25  # chosen on training-clip poses by scripts/tune_prior_term.py (docs/solver.md)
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


def _max_error(skel, pose, truth, rows):
    return float(np.linalg.norm(skel.marker_positions(pose.R_local)[rows] - truth[rows], axis=1).max())


def clicks_to_right(puppet: Puppet, skel, pr, result, options, tolerance_m):
    """Limb clicks from ``result`` (the first answer) to a pose with every marker within ``tolerance_m`` of
    the truth, or None when clicking each limb through its cycle does not get there."""
    truth = skel.marker_positions(pr.pose.R_local)
    flipper = LimbFlipper(puppet, pr.points_px, pr.cameras, options=options)
    clicks, current = 0, result
    for k, limb in enumerate(flipper.limbs):
        rows = list(limb.markers)
        n_choices = flipper.choices(current)[k].n_choices
        trial, tries = current, 0
        while _max_error(skel, trial.pose, truth, rows) >= tolerance_m and tries < n_choices - 1:
            trial = flipper.flip(trial, k)
            tries += 1
        if _max_error(skel, trial.pose, truth, rows) < tolerance_m:
            clicks, current = clicks + tries, trial
    return clicks if _max_error(skel, current.pose, truth, list(range(len(truth)))) < tolerance_m else None


def run_population(puppet: Puppet, poses, prior, *, seed=0, noise_px=0.5, progress=False, desc="single",
                   flips=False):
    """Solve one-camera problems of ``poses`` (list of Pose) with ``prior`` (a PosePrior, or False for none);
    the cameras and noise come from ``seed``, so two calls with the same poses and seed see the same images.
    ``flips``: also count the limb clicks to the right pose. Returns the row of the table (see the module
    docstring)."""
    rng = np.random.default_rng(seed)
    skel = Skeleton(puppet)
    options = SolverOptions(pose_prior=prior)
    first, top4, every, first2, top42, every2, ms, count, clicks = [], [], [], [], [], [], [], [], []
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
            if flips:
                clicks.append(clicks_to_right(puppet, skel, pr, result, options, RIGHT_PCT / 100 * puppet.height_m)
                              if result else None)
            bar.update(1)
    reached = [c for c in clicks if c is not None]
    flip_figures = {"flips_to_right": float(np.median(reached)) if reached else None,
                    "flips_worst": max(reached) if reached else None,
                    "flips_reached": len(reached) / len(clicks) if clicks else None}
    return {"problems": len(poses), "ranked_first_right": float(np.mean(first)), "right_in_top4": float(np.mean(top4)),
            "right_in_all": float(np.mean(every)), "ranked_first_right_2pct": float(np.mean(first2)),
            "right_in_top4_2pct": float(np.mean(top42)), "right_in_all_2pct": float(np.mean(every2)),
            "median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95)),
            "median_hypotheses": float(np.median(count)), **flip_figures}


def run_hidden_end(puppet: Puppet, poses, weight_px, *, seed=0, noise_px=0.5):
    """One camera, one limb's end marker (wrist or ankle, drawn per problem) hidden, solved with the pose prior
    as a term inside the LM fit at ``weight_px`` (0: without it; the ranking uses the prior either way). Returns
    ``ranked_first_right``, ``right_in_top4`` and ``median_hidden_err_pct``: the hidden marker's distance from
    the truth in the first answer, in the pelvis frame, % of the height."""
    rng = np.random.default_rng(seed)
    skel = Skeleton(puppet)
    ends = [puppet.marker_names.index(n) for n in ("l_wrist", "r_wrist", "l_ankle", "r_ankle")]
    options = SolverOptions(pose_prior_weight_px=float(weight_px))
    first, top4, hidden = [], [], []
    for pose in poses:
        pr = make_problem(puppet, rng, n_cameras=1, noise_px=noise_px, pose=pose)
        m = ends[int(rng.integers(len(ends)))]
        pts = pr.points_px.copy()
        pts[:, m] = np.nan
        result = solve(puppet, pts, pr.cameras, options=options)
        err = hypothesis_errors_pct(skel, result, pose, puppet.height_m)
        first.append(bool((err[:1] < RIGHT_PCT).any()))
        top4.append(bool((err[:4] < RIGHT_PCT).any()))
        if result:
            d = skel.marker_positions(result.pose.R_local)[m] - skel.marker_positions(pose.R_local)[m]
            hidden.append(float(np.linalg.norm(d)) / puppet.height_m * 100)
    return {"problems": len(poses), "weight_px": float(weight_px), "ranked_first_right": float(np.mean(first)),
            "right_in_top4": float(np.mean(top4)),
            "median_hidden_err_pct": float(np.median(hidden)) if hidden else None}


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
                                 noise_px=noise_px, progress=progress, desc=f"{population} prior={with_prior}",
                                 flips=True)
            rows.append({"population": population, "prior": with_prior, **row})
    hidden = []
    poses = population_poses(puppet, "held_out_real", problems, np.random.default_rng([seed, 7]))
    for w in (0.0, PRIOR_TERM_WEIGHT_PX):
        hidden.append({"population": "held_out_real", **run_hidden_end(puppet, poses, w, seed=seed + 7000,
                                                                          noise_px=noise_px)})
    return {"config": {"problems": problems, "seed": seed, "noise_px": noise_px, "width": 640, "height": 480,
                       "focal_px": 600.0, "elevation_deg": 20.0, "distance_heights": [2.0, 3.0],
                       "puppet": puppet.name, "right_pct_height": RIGHT_PCT, "strict_pct_height": STRICT_PCT,
                       "held_out_clips": list(prior_clips.HELD_OUT), "prior_source": prior.source,
                       "prior_ranking_weight_px": prior.ranking_weight_px},
            "rows": rows, "hidden_end_rows": hidden}


def format_table(report):
    """The report as a fixed-width text table."""
    head = (f"{'population':<14} {'prior':<5} {'first':>7} {'top4':>7} {'all':>7} {'first2%':>8} {'top4 2%':>8} "
            f"{'flips':>6} {'reached':>8} {'median ms':>10} {'p95 ms':>8}")
    lines = [head, "-" * len(head)]
    for r in report["rows"]:
        flips = "-" if r["flips_to_right"] is None else f"{r['flips_to_right']:.0f}"
        reached = "-" if r["flips_reached"] is None else f"{100 * r['flips_reached']:.1f}%"
        lines.append(f"{r['population']:<14} {'yes' if r['prior'] else 'no':<5} {100 * r['ranked_first_right']:>6.1f}% "
                     f"{100 * r['right_in_top4']:>6.1f}% {100 * r['right_in_all']:>6.1f}% "
                     f"{100 * r['ranked_first_right_2pct']:>7.1f}% {100 * r['right_in_top4_2pct']:>7.1f}% "
                     f"{flips:>6} {reached:>8} {r['median_ms']:>10.2f} {r['p95_ms']:>8.2f}")
    c = report["config"]
    if report.get("hidden_end_rows"):
        lines += ["", "one limb's end marker hidden (held-out real poses), the prior as a term in the LM fit:",
                  f"{'prior term':<12} {'first':>7} {'top4':>7} {'hidden marker err %h (median)':>30}"]
        for r in report["hidden_end_rows"]:
            term = "off" if r["weight_px"] == 0 else f"{r['weight_px']:g} px"
            err = "-" if r["median_hidden_err_pct"] is None else f"{r['median_hidden_err_pct']:.2f}"
            lines.append(f"{term:<12} {100 * r['ranked_first_right']:>6.1f}% {100 * r['right_in_top4']:>6.1f}% "
                         f"{err:>30}")
    lines.append(f"(right: every marker within {c['right_pct_height']:g}% of the height of the truth in the pelvis "
                 f"frame; 2% columns with {c['strict_pct_height']:g}%; flips: median limb clicks from the first "
                 f"answer to a right pose where clicks reach one, reached: how often; {c['problems']} problems per "
                 f"population, held-out clips {', '.join(c['held_out_clips'])})")
    return "\n".join(lines)
