"""The sample sessions in ``sample_videos/``, rendered deterministically (fixed seeds) by
``puppetcam synth --samples``.

  keyframes   2 cameras, 640x480, 30 fps: four held poses with short eased moves, a hand doing the moves
  walk        2 cameras, 640x480, 30 fps: the CMU walk (subject 2, trial 1) retargeted onto the puppet, in place
  shots       1 camera, 640x480 JPEG stills: three held poses, two shot from 3 and 2 places around the puppet
              (orbit) and one on a turntable, with a ``shots.json`` manifest and each pose's ``truth.json``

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
SAMPLES = {"keyframes": 401, "walk": 402, "shots": 403}  # name -> seed (the names of puppetcam.data.SAMPLE_SESSIONS)


def make_sample(name, puppet: Puppet, out_root, calib_root, *, bvh_path=DEFAULT_BVH):
    """Render one named sample session into ``out_root/name``; returns its folder."""
    if name not in SAMPLES:
        raise ValueError(f"unknown sample {name!r}; samples are {', '.join(SAMPLES)}")
    rng = np.random.default_rng(SAMPLES[name])
    if name == "shots":
        return make_shot_sample(Path(out_root) / name, puppet, rng, calib_root)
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


# the shots sample: (pose folder, turntable?, shots, degrees apart); one camera, 640x480, f = 600 px
SHOT_POSES = (("pose1", False, 3, 45.0), ("pose2", False, 2, 60.0), ("pose3", True, 3, 40.0))


def make_shot_sample(folder, puppet: Puppet, rng, calib_root):
    """The shots sample: per held pose a subfolder of JPEG shots with its ``truth.json``, the camera's
    calibration, and ``shots.json`` naming which shots are of which pose. Returns the folder."""
    from ..calibration.yaml_io import intrinsics_yaml
    from ..fileio import atomic_write_json, atomic_write_text
    from ..model.kinematics import pose_from_angles
    from ..shots.folder import MANIFEST_NAME, HeldPose, ShotFile, manifest_document
    from .motion import key_poses
    from .session import FIXED_TIME
    from .shots import orbit_shots, turntable_shots, write_shot_folder

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    poses, camera = [], None
    for name, turntable, n_shots, spacing in SHOT_POSES:
        make = turntable_shots if turntable else orbit_shots
        pose = pose_from_angles(puppet, key_poses(puppet, rng, 1)[0])  # as `puppetcam synth --shots` draws them
        synthetic = make(puppet, rng, n_shots=n_shots, spacing_deg=spacing, pose=pose)
        write_shot_folder(folder / name, puppet, synthetic, rng, overwrite=True, suffix=".jpg",
                          calibrations=False)  # the sample's one calibration sits beside its manifest
        camera = synthetic.cameras[0]
        poses.append(HeldPose(name, tuple(ShotFile(f"{name}/shot{n + 1:02d}.jpg") for n in range(n_shots))))
    text = intrinsics_yaml(camera, camera_name="synthetic cam0", calibration_time=FIXED_TIME)
    atomic_write_text(folder / "cam0.calib.yaml", text)
    if calib_root is not None:
        Path(calib_root).mkdir(parents=True, exist_ok=True)
        atomic_write_text(Path(calib_root) / "shots_cam0.yaml", text)
    note = ("one webcam: pose1 and pose2 shot from places around the puppet, pose3 on a turntable in front of "
            "the fixed camera; each pose folder's truth.json holds the ground truth")
    atomic_write_json(folder / MANIFEST_NAME, manifest_document(poses, {"cam0": "cam0.calib.yaml"}, note=note))
    return folder
