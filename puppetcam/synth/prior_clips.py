"""Which real-motion clips train the pose prior and which are held out to measure it, retargeted onto a puppet.

Held out: the three DeepMimic clips bundled with the package (kick, punch, walk), so the measurement runs the
same in a fresh clone without ``../shared/motion``. Trained on: the other ten DeepMimic clips and the CMU walk
(subject 2, trial 1), all from ``../shared/motion`` (or ``$PUPPETCAM_MOTION_DIR``). The CMU walk is a walk
too, so the held-out walk is not a motion the prior has never seen: kick and punch are the harder test.
"""

from __future__ import annotations

import numpy as np

from ..model.puppet import Puppet
from .bvh_motion import load_bvh
from .deepmimic import bundled_deepmimic_clips, deepmimic_dir, load_deepmimic, retarget_deepmimic
from .retarget import retarget_bvh

HELD_OUT = ("kick", "punch", "walk")
TRAINING_DEEPMIMIC = ("backflip", "cartwheel", "crawl", "getup_facedown", "getup_faceup", "jump", "roll", "run",
                      "spin", "spinkick")
CMU_WALK = "cmu_02_01_walk"
TRAINING = TRAINING_DEEPMIMIC + (CMU_WALK,)
FPS = 30.0


def motion_dir():
    """The ``motion`` folder holding ``deepmimic/`` and the CMU clip (FileNotFoundError saying where it looked)."""
    return deepmimic_dir().parent


def training_motions(puppet: Puppet, *, fps=FPS):
    """The training clips retargeted onto ``puppet``: dict name -> PuppetMotion. Needs ``../shared/motion``."""
    folder = motion_dir()
    out = {name: retarget_deepmimic(puppet, load_deepmimic(folder / "deepmimic" / f"{name}.txt"), fps=fps)
           for name in TRAINING_DEEPMIMIC}
    out[CMU_WALK] = retarget_bvh(puppet, load_bvh(folder / f"{CMU_WALK}.bvh"), fps=fps)
    return out


def held_out_motions(puppet: Puppet, *, fps=FPS):
    """The held-out clips (bundled with the package) retargeted onto ``puppet``: dict name -> PuppetMotion."""
    by_name = {p.stem: p for p in bundled_deepmimic_clips()}
    return {name: retarget_deepmimic(puppet, load_deepmimic(by_name[name]), fps=fps) for name in HELD_OUT}


def poses_of(motions):
    """Every frame's pose of the motions (dict name -> PuppetMotion), clip after clip: list of Pose."""
    return [p for m in motions.values() for p in m.poses]


def stacked_rotations(motions):
    """Every frame's local rotations of the motions: ndarray, shape (F, N, 3, 3)."""
    return np.stack([p.R_local for p in poses_of(motions)])
