"""Would another pose prior or another ranking rank one-view hypotheses better? Leave-clips-out cross-validation.

    python scripts/pose_prior_cv.py [--problems N]

Only the prior's training clips are read (the held-out clips that ``puppetcam bench single`` measures with are
not). One-camera problems are made from training frames (seeded apart from the build script's); every
per-limb combination of each is polished once (puppetcam.bench.single_why.enumerate_all). The clips are split
into three folds; for each variant a prior is fitted on two folds and scores the problems of the third, so
every problem is scored by a prior that never saw its clip. Printed per variant: ranked first right, right in
the top 4, right in all 8 kept (distinct within 2 % of the height, as the solver keeps them), for
  calibrated  image nats (SSR / 2 sigma^2) + prior nats + 20 nats per radian of limit violation
  solver      the solver's own score: RMS px + 20 px per radian + w px per nat, behind a fit gate at 2x the best RMS
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
SEED = 77
FOLDS = ((0, 3, 6, 9), (1, 4, 7, 10), (2, 5, 8))
VARIANTS = (  # components, covariance regularisation, limb groups (indices into pose_prior.LIMBS)
    (6, 0.01, ((0,), (1,), (2,), (3,))),  # the shipped prior's settings
    (3, 0.01, ((0,), (1,), (2,), (3,))),
    (12, 0.01, ((0,), (1,), (2,), (3,))),
    (6, 0.03, ((0,), (1,), (2,), (3,))),
    (6, 0.1, ((0,), (1,), (2,), (3,))),
    (6, 0.03, ((0, 1), (2, 3))),  # arms together, legs together: each conditioned on its twin
    (6, 0.03, ((0, 1, 2, 3),)),  # the whole figure in one mixture
)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", type=int, default=150)
    args = parser.parse_args(argv)
    import puppetcam
    from puppetcam.bench.single_why import enumerate_all
    from puppetcam.model import gmm
    from puppetcam.model import pose_prior as pp
    from puppetcam.model.kinematics import Skeleton
    from puppetcam.solve import SolverOptions
    from puppetcam.synth import prior_clips
    from puppetcam.synth.problems import make_problem

    puppet = puppetcam.default_puppet()
    skel = Skeleton(puppet)
    h = puppet.height_m
    motions = prior_clips.training_motions(puppet)
    clip_of = np.concatenate([[k] * len(m.poses) for k, m in enumerate(motions.values())])
    frames = prior_clips.poses_of(motions)
    index = pp.default_pose_prior().check_puppet(puppet)
    F_all = pp.limb_features(puppet, index, np.stack([p.R_local for p in frames]))
    rng = np.random.default_rng(SEED)
    chosen = rng.choice(len(frames), size=args.problems, replace=False)
    problems = []
    for n, i in enumerate(chosen):
        pose = frames[i]
        pr = make_problem(puppet, rng, n_cameras=1, noise_px=0.5, pose=pose)
        hyps = enumerate_all(puppet, pr, SolverOptions())
        truth = skel.marker_positions(pose.R_local)
        P = np.stack([skel.marker_positions(x["result"].pose.R_local) for x in hyps])
        problems.append({
            "clip": clip_of[i], "P": P,
            "right": np.linalg.norm(P - truth, axis=2).max(axis=1) / h * 100 < 5.0,
            "image": np.array([x["image_nats"] for x in hyps]), "limits": np.array([x["limits_rad"] for x in hyps]),
            "rms": np.array([x["result"].rms_px for x in hyps]),
            "F": pp.limb_features(puppet, index, np.stack([x["result"].pose.R_local for x in hyps]))})
        print(f"\rproblem {n + 1}/{args.problems}", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    names = tuple(tuple(n) for n in pp.LIMBS)

    def ranked(pr, score):
        distinct = []
        for k in np.argsort(score, kind="stable"):
            if all(np.linalg.norm(pr["P"][k] - pr["P"][d], axis=1).max() > 0.02 * h for d in distinct):
                distinct.append(k)
            if len(distinct) == 8:
                break
        ok = pr["right"][distinct]
        return ok[:1].any(), ok[:4].any(), ok.any()

    for K, reg, groups in VARIANTS:
        for fold in FOLDS:
            F = F_all[~np.isin(clip_of, fold)]
            F = np.concatenate([F, pp.mirrored(F, names)])
            models = []
            for g in groups:
                w, mu, cov, _, _ = gmm.fit_gmm(F[:, list(g)].reshape(len(F), -1), K, np.random.default_rng(0), reg=reg)
                models.append((g, w, mu, cov))
            for pr in problems:
                if pr["clip"] in fold:
                    pr["nll"] = -sum(gmm.log_density(pr["F"][:, list(g)].reshape(len(pr["F"]), -1), w, mu, cov)
                                     for g, w, mu, cov in models)
        calibrated = np.mean([ranked(pr, pr["image"] + pr["nll"] + 20.0 * pr["limits"]) for pr in problems], axis=0)
        line = f"K={K:<2} reg={reg:<5} groups={len(groups)}  calibrated {np.round(100 * calibrated, 1)}"
        for w in (1.6, 3.2):
            gate = [1e6 * (pr["rms"] > 2.0 * pr["rms"].min()) for pr in problems]
            solver = np.mean([ranked(pr, g + pr["rms"] + 20.0 * pr["limits"] + w * pr["nll"])
                              for pr, g in zip(problems, gate)], axis=0)
            line += f"  solver w={w} {np.round(100 * solver, 1)}"
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
