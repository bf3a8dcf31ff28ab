"""Choose the weight of the pose prior as a term inside the LM fit (SolverOptions.pose_prior_weight_px).

    python scripts/tune_prior_term.py [--problems N]

One camera, one limb's end marker hidden, poses from the prior's *training* clips (the held-out clips that
``puppetcam bench single`` measures with are not read), seeds apart from the bench's; prints per weight the
share ranked first right, in the top 4 and the hidden marker's median error (puppetcam.bench.single.run_hidden_end).
The weight in puppetcam.bench.single.PRIOR_TERM_WEIGHT_PX was chosen from this output (docs/solver.md).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
WEIGHTS = (0.0, 0.1, 0.25, 0.5, 1.0)
SEED = 555


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", type=int, default=120)
    args = parser.parse_args(argv)
    import puppetcam
    from puppetcam.bench.single import run_hidden_end
    from puppetcam.synth import prior_clips

    puppet = puppetcam.default_puppet()
    frames = prior_clips.poses_of(prior_clips.training_motions(puppet))
    rng = np.random.default_rng(SEED)
    poses = [frames[i] for i in rng.choice(len(frames), args.problems, replace=False)]
    for w in WEIGHTS:
        row = run_hidden_end(puppet, poses, w, seed=SEED + 1)
        print(f"weight {w:4.2f} px: first {100 * row['ranked_first_right']:5.1f}%  top4 "
              f"{100 * row['right_in_top4']:5.1f}%  hidden marker median error {row['median_hidden_err_pct']:.2f} %h")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
