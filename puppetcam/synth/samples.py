"""The sample sessions in ``sample_videos/``, rendered deterministically (fixed seeds) by
``puppetcam synth --samples``.

  keyframes   2 cameras, 640x480, 30 fps: four held poses with short eased moves, a hand doing the moves
  walk        2 cameras, 640x480, 30 fps: the CMU walk (subject 2, trial 1) retargeted onto the puppet, in place

Calibration files go to ``calib/samples/<name>_camN.yaml`` and are copied into each session.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ..data import SAMPLES_DIR
from ..model.puppet import Puppet
from .bvh_motion import load_bvh
from .motion import keyframe_motion
from .retarget import retarget_bvh
from .session import ring_of_cameras, write_synth_session

logger = logging.getLogger(__name__)

REPO = Path(__file__).resolve().parents[2]
DEFAULT_BVH = REPO.parent / "shared" / "motion" / "cmu_02_01_walk.bvh"
SAMPLES = {"keyframes": 401, "walk": 402}  # name -> seed (the names of puppetcam.data.SAMPLE_SESSIONS)


def make_sample(name, puppet: Puppet, out_root, calib_root, *, bvh_path=DEFAULT_BVH):
    """Render one named sample session into ``out_root/name``; returns its folder."""
    if name not in SAMPLES:
        raise ValueError(f"unknown sample {name!r}; samples are {', '.join(SAMPLES)}")
    rng = np.random.default_rng(SAMPLES[name])
    if name == "keyframes":
        motion = keyframe_motion(puppet, rng, keys=4, hold_s=0.5, move_s=0.35, fps=30.0)
        cameras = ring_of_cameras(2, spread_deg=70.0, elevation_deg=12.0, distance_m=0.72)
    else:
        motion = retarget_bvh(puppet, load_bvh(bvh_path), fps=30.0, speed=1.0, in_place=True)
        cameras = ring_of_cameras(2, spread_deg=90.0, elevation_deg=18.0, distance_m=0.8)
    return write_synth_session(Path(out_root) / name, puppet, motion, cameras, rng, calib_dir=calib_root,
                               session_name=name, disturbance=0.3, noise_scale=0.3, texture=False,
                               overwrite=True)


def make_samples(puppet: Puppet, out_root=SAMPLES_DIR, calib_root=REPO / "calib" / "samples", *,
                 bvh_path=DEFAULT_BVH):
    """Render every sample; returns their folders."""
    return [make_sample(name, puppet, out_root, calib_root, bvh_path=bvh_path) for name in SAMPLES]
