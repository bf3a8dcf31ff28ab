"""Rebuild the pose prior shipped as puppetcam/model/data/pose_prior.json from the clips in ../shared/motion.

    python scripts/build_pose_prior.py [--out FILE] [--problems N] [--motion-dir DIR]

1. Retarget the training clips (puppetcam.synth.prior_clips.TRAINING: ten DeepMimic clips and the CMU walk)
   onto the bundled mannequin at 30 fps; the held-out clips (kick, punch, walk) are not read.
2. Fit, per limb, a Gaussian mixture (COMPONENTS components, REG added to each covariance's diagonal) to the
   bone directions of every training frame and its mirror image (puppetcam.model.pose_prior).
3. Choose the ranking weight (pixels per nat) on one-camera problems made from training frames: the weight of
   WEIGHTS that ranks the right hypothesis first most often (ties: the smaller weight).
Seeded: the same clips give the same file.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

COMPONENTS = 6
REG = 0.01
WEIGHTS = (0.0, 0.4, 0.8, 1.6, 3.2, 6.4)
SEED = 0


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "puppetcam" / "model" / "data" / "pose_prior.json")
    parser.add_argument("--problems", type=int, default=150, help="training problems the weight is chosen on")
    parser.add_argument("--motion-dir", type=Path, default=None, help="folder holding deepmimic/ and the CMU "
                                                                       "clip (default: ../shared/motion)")
    args = parser.parse_args(argv)
    if args.motion_dir is not None:
        os.environ["PUPPETCAM_MOTION_DIR"] = str(args.motion_dir)

    from puppetcam.bench.single import run_population
    from puppetcam.model import default_puppet
    from puppetcam.model.pose_prior import fit_pose_prior, save_pose_prior
    from puppetcam.synth import prior_clips
    from puppetcam.synth.deepmimic import DEEPMIMIC_CREDIT
    from puppetcam.synth.retarget import CMU_CREDIT

    puppet = default_puppet()
    motions = prior_clips.training_motions(puppet)
    R = prior_clips.stacked_rotations(motions)
    print(f"{len(R)} training frames from {', '.join(motions)}")
    prior = fit_pose_prior(puppet, R, np.random.default_rng(SEED), components=COMPONENTS, reg=REG,
                           training_clips=tuple(motions), held_out_clips=prior_clips.HELD_OUT,
                           credits=(CMU_CREDIT, DEEPMIMIC_CREDIT))
    rng = np.random.default_rng(SEED + 1)
    frames = prior_clips.poses_of(motions)
    poses = [frames[i] for i in rng.choice(len(frames), size=args.problems, replace=False)]
    best = None
    for w in WEIGHTS:
        row = run_population(puppet, poses, replace(prior, ranking_weight_px=w), seed=SEED + 2)
        print(f"weight {w:5.2f} px/nat: ranked first right {100 * row['ranked_first_right']:5.1f}%, "
              f"in top 4 {100 * row['right_in_top4']:5.1f}%, in all {100 * row['right_in_all']:5.1f}%")
        score = (row["ranked_first_right"], row["right_in_top4"])
        if best is None or score > best[0]:
            best = (score, w)
    prior = replace(prior, ranking_weight_px=best[1])
    save_pose_prior(args.out, prior)
    print(f"chose {best[1]} px/nat; wrote {args.out} ({args.out.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
