"""Synthetic shot sets with ground truth: one camera at several positions around a held pose, or a turntable.

:func:`orbit_shots` walks one camera around the figure ``spacing_deg`` apart (the animator moving the webcam);
:func:`turntable_shots` keeps the camera fixed and turns the figure about its vertical axis (the puppet on a
turntable). Both give image points with Gaussian noise (fast), and with ``move_fraction`` one limb moved
between two shots by that share of the figure's height (what the held-pose check must catch).
:func:`rig_shots` is a locked rig of two cameras firing together plus a hand-held camera elsewhere.
:func:`render_shots` draws the shots as images, so detection can run on them. Frame 0's root frame is the
world: y up, the figure facing +z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.kinematics import Pose, Skeleton, angles_from_pose, pose_from_angles
from ..model.puppet import Puppet
from ..model.views import View
from ..shots.shotset import FrameSource, Shot, ShotSet
from .problems import look_at, pinhole, project_points, random_pose

MOVE_TRIES = 50


@dataclass(frozen=True)
class SyntheticShots:
    """A shot set and its ground truth.

    poses : per shot the pose it saw (all the same unless a limb moved)
    views : per shot the figure's true view; azimuth_deg : (S,) where the camera stood relative to the figure
    moved_joint : the joint whose DOFs changed ("" when the pose was held); moved_markers : the marker names that
    moved with it; moved_before : the first shot (0-based) that saw the moved pose (0 when held)
    rig : the true :class:`~puppetcam.shots.ShotRig` of :func:`rig_shots` (None otherwise)
    """

    shot_set: ShotSet
    poses: tuple
    views: tuple
    cameras: tuple
    azimuth_deg: np.ndarray
    clean_px: np.ndarray
    moved_joint: str = ""
    moved_markers: tuple = ()
    moved_before: int = 0
    rig: object = None

    @property
    def pose(self) -> Pose:
        """The pose of the first shot (the held pose)."""
        return self.poses[0]


def _azimuths(n_shots, spacing_deg, rng):
    if not (isinstance(n_shots, int) and 1 <= n_shots <= 16):
        raise ValueError(f"n_shots must be an integer from 1 to 16, got {n_shots!r}")
    if not 0 < spacing_deg <= 180:
        raise ValueError(f"spacing_deg must be in (0, 180], got {spacing_deg!r}")
    return rng.uniform(0.0, 360.0) + spacing_deg * np.arange(n_shots)


def orbit_shots(puppet: Puppet, rng: np.random.Generator, *, n_shots=2, spacing_deg=45.0, noise_px=0.5,
                pose=None, elevation_deg=10.0, distance_heights=2.5, width=640, height=480, focal_px=600.0,
                move_fraction=0.0, camera_id="cam0") -> SyntheticShots:
    """One camera at ``n_shots`` positions ``spacing_deg`` apart around a held pose (random within the limits
    unless given), ``distance_heights`` figure heights away, elevations jittered around ``elevation_deg``.

    move_fraction : when > 0, a random limb moves between two consecutive shots so that one of its markers
        shifts by this share of the figure's height (see :func:`move_limb`)
    """
    az = _azimuths(n_shots, spacing_deg, rng)
    el = elevation_deg + rng.uniform(-5.0, 5.0, n_shots)
    h = puppet.height_m
    views = []
    for a, e in zip(np.radians(az), np.radians(el)):
        target = rng.normal(0.0, 0.03 * h, 3)
        d = distance_heights * h * rng.uniform(0.9, 1.1)
        position = target + d * np.array([math.cos(e) * math.sin(a), math.sin(e), math.cos(e) * math.cos(a)])
        views.append(look_at(position, target))
    return _shots(puppet, rng, views, az, pose, noise_px, pinhole(width, height, focal_px), move_fraction,
                  [camera_id] * n_shots)


def turntable_shots(puppet: Puppet, rng: np.random.Generator, *, n_shots=2, spacing_deg=45.0, noise_px=0.5,
                    pose=None, elevation_deg=10.0, distance_heights=2.5, width=640, height=480, focal_px=600.0,
                    move_fraction=0.0, camera_id="cam0") -> SyntheticShots:
    """The camera fixed, the figure turned ``spacing_deg`` about its vertical (y) axis between shots, on a
    turntable under its root. Same arguments as :func:`orbit_shots`."""
    az = _azimuths(n_shots, spacing_deg, rng)
    h = puppet.height_m
    e = math.radians(elevation_deg)
    position = distance_heights * h * np.array([0.0, math.sin(e), math.cos(e)])
    camera = look_at(position, np.zeros(3))
    views = []
    for a in np.radians(az):
        c, s = math.cos(a), math.sin(a)
        R_turn = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])  # turning the figure by -a = camera by +a
        views.append(View(camera.R_cam_from_root @ R_turn, camera.t_cam_from_root))
    return _shots(puppet, rng, views, az, pose, noise_px, pinhole(width, height, focal_px), move_fraction,
                  [camera_id] * n_shots)


def rig_shots(puppet: Puppet, rng: np.random.Generator, *, rig_deg=40.0, n_moments=1, hand_shots=1,
              hand_spacing_deg=45.0, noise_px=0.5, pose=None, elevation_deg=10.0, distance_heights=2.5, width=640,
              height=480, focal_px=600.0, move_fraction=0.0) -> SyntheticShots:
    """A locked rig of two cameras (``rig0``, ``rig1``, ``rig_deg`` apart around the figure, both aimed at it)
    that fire together ``n_moments`` times, the whole rig carried ``hand_spacing_deg`` further round between
    moments, then ``hand_shots`` shots of a hand-held camera ``hand`` moved ``hand_spacing_deg`` further each.

    Shots are in that order, a moment's two shots labelled with ``moment`` "1", "2", ...; the true rig (rig0's
    frame) is ``.rig``. move_fraction : when > 0, a limb moves between two moments (or before a hand-held shot),
    never between the two shots of one moment.
    """
    from ..shots.rig import ShotRig
    from ..model.views import Rig

    if not (isinstance(n_moments, int) and n_moments >= 1) or not (isinstance(hand_shots, int) and hand_shots >= 0):
        raise ValueError(f"n_moments must be >= 1 and hand_shots >= 0, got {n_moments!r}, {hand_shots!r}")
    if 2 * n_moments + hand_shots > 16:
        raise ValueError(f"{2 * n_moments + hand_shots} shots: a shot set holds at most 16")
    if not 0 < rig_deg <= 180:
        raise ValueError(f"rig_deg must be in (0, 180], got {rig_deg!r}")
    h = puppet.height_m
    start = rng.uniform(0.0, 360.0)
    e = math.radians(elevation_deg)

    def camera_at(az_deg, target, d):
        a = math.radians(az_deg)
        return look_at(target + d * np.array([math.cos(e) * math.sin(a), math.sin(e), math.cos(e) * math.cos(a)]),
                       target)

    # the rig's own geometry, fixed once: rig1 relative to rig0
    d0, d1 = (distance_heights * h * rng.uniform(0.9, 1.1, 2))
    v0, v1 = camera_at(0.0, np.zeros(3), d0), camera_at(rig_deg, np.zeros(3), d1)
    R_rel = v1.R_cam_from_root @ v0.R_cam_from_root.T
    t_rel = v1.t_cam_from_root - R_rel @ v0.t_cam_from_root
    rig = ShotRig(("rig0", "rig1"), Rig(np.stack([np.eye(3), R_rel]), np.stack([np.zeros(3), t_rel])))
    views, az, ids, moments = [], [], [], []
    for k in range(n_moments):
        a = start + k * hand_spacing_deg
        c, s_ = math.cos(math.radians(a)), math.sin(math.radians(a))
        R_turn = np.array([[c, 0.0, -s_], [0.0, 1.0, 0.0], [s_, 0.0, c]])  # the rig carried round by a
        R0 = v0.R_cam_from_root @ R_turn
        t0 = v0.t_cam_from_root + R0 @ rng.normal(0.0, 0.03 * h, 3)
        views += [View(R0, t0), View(R_rel @ R0, R_rel @ t0 + t_rel)]
        az += [a, a + rig_deg]
        ids += ["rig0", "rig1"]
        moments += [str(k + 1)] * 2
    for k in range(hand_shots):
        a = start + rig_deg + (n_moments + k) * hand_spacing_deg
        views.append(camera_at(a, rng.normal(0.0, 0.03 * h, 3), distance_heights * h * rng.uniform(0.9, 1.1)))
        az.append(a)
        ids.append("hand")
        moments.append(None)
    cuts = [s for s in range(1, len(views)) if moments[s] is None or moments[s] != moments[s - 1]]
    out = _shots(puppet, rng, views, az, pose, noise_px, pinhole(width, height, focal_px), move_fraction, ids,
                 moments=moments, cuts=cuts)
    return SyntheticShots(**{**out.__dict__, "rig": rig})


def _shots(puppet, rng, views, az, pose, noise_px, camera, move_fraction, camera_ids, *, moments=None, cuts=None):
    S = len(views)
    pose = random_pose(puppet, rng) if pose is None else pose
    poses = [pose] * S
    moments = [None] * S if moments is None else moments
    moved_joint, moved_markers, before = "", (), 0
    if move_fraction > 0:
        if S < 2 or (cuts is not None and not cuts):
            raise ValueError("move_fraction needs at least two shots (two moments): a move happens between shots")
        # any shot but the first may see the moved pose; with moments only one that starts a moment
        before = int(rng.integers(1, S)) if cuts is None else int(rng.choice(cuts))
        moved, moved_joint, moved_markers = move_limb(puppet, pose, rng, fraction=move_fraction)
        poses = [pose] * before + [moved] * (S - before)
    clean = np.concatenate([project_points(puppet, p, [v], [camera]) for p, v in zip(poses, views)])
    noisy = clean + rng.normal(0.0, noise_px, clean.shape)
    shots = ShotSet(tuple(Shot(noisy[s], camera_ids[s], camera, FrameSource(f"synthetic:{s}", s), moments[s])
                          for s in range(S)))
    return SyntheticShots(shots, tuple(poses), tuple(views), (camera,) * S, np.asarray(az, dtype=float), clean,
                          moved_joint, moved_markers, before)


def move_limb(puppet: Puppet, pose: Pose, rng: np.random.Generator, *, fraction, joint=None):
    """The pose with one limb joint's DOFs changed (within the joint limits) so that the marker that moves most
    moves by ``fraction`` of the figure's height.

    joint : the joint to move (default: a random one with DOFs whose move reaches ``fraction``)
    Returns (pose, joint name, names of the markers that moved by more than 1 % of the height).
    """
    if not 0 < fraction < 1:
        raise ValueError(f"fraction must be in (0, 1), got {fraction!r}")
    skel = Skeleton(puppet)
    P0 = skel.marker_positions(pose.R_local)
    angles = angles_from_pose(puppet, pose)
    starts = np.cumsum([0] + [j.n_dof for j in puppet.joints])
    movable = [i for i, j in enumerate(puppet.joints) if j.n_dof and i > 0] if joint is None \
        else [puppet.index(joint)]
    target = fraction * puppet.height_m
    for _ in range(MOVE_TRIES):
        i = int(rng.choice(movable))
        j = puppet.joints[i]
        direction = rng.normal(size=j.n_dof)
        direction /= np.linalg.norm(direction)
        lo, hi = j.limits[:, 0], j.limits[:, 1]
        here = angles[starts[i]:starts[i + 1]]

        def moved(step):
            a = angles.copy()
            a[starts[i]:starts[i + 1]] = np.clip(here + step * direction, lo, hi)
            return a, float(np.linalg.norm(skel.marker_positions(pose_from_angles(puppet, a).R_local) - P0,
                                           axis=1).max())

        a_far, d_far = moved(math.pi)
        if d_far < target:
            continue
        lo_s, hi_s = 0.0, math.pi
        for _ in range(40):  # bisect the step to the target displacement
            mid = 0.5 * (lo_s + hi_s)
            if moved(mid)[1] < target:
                lo_s = mid
            else:
                hi_s = mid
        a, _ = moved(hi_s)
        new = pose_from_angles(puppet, a)
        shift = np.linalg.norm(skel.marker_positions(new.R_local) - P0, axis=1)
        names = tuple(puppet.marker_names[m] for m in np.flatnonzero(shift > 0.01 * puppet.height_m))
        return new, j.name, names
    raise ValueError(f"no limb of this pose can move by {fraction:g} of the height within its limits")


def render_shots(puppet: Puppet, synthetic: SyntheticShots, rng: np.random.Generator, *, look=None):
    """Each shot drawn as a webcam image over a plain, lightly textured background: list of (H, W, 3) uint8 BGR,
    and per shot the markers' visibility (M,) bool (at least half of the marker shows)."""
    from .disturb import Degradation, clutter_background, degrade
    from .raster import Raster
    from .render import render_figure

    images, visible = [], []
    for pose, view, cam in zip(synthetic.poses, synthetic.views, synthetic.cameras):
        raster = Raster(cam.K, cam.width, cam.height)
        background = clutter_background(cam.width, cam.height, rng, clutter=False, texture=True)
        truth = render_figure(raster, puppet, pose, view, cam, look=look, background_rgb=background)
        images.append(degrade(raster.colour, rng, Degradation()))
        visible.append(truth.visible)
    return images, visible


TRUTH_FORMAT = "puppetcam.shots-truth"
TRUTH_VERSION = 1


def write_shot_folder(folder, puppet: Puppet, synthetic: SyntheticShots, rng: np.random.Generator, *,
                      overwrite=False, suffix=".png", jpeg_quality=90, calibrations=True, calib_dir=None):
    """Render the shots into ``folder``: ``shot01.png`` ... and ``truth.json`` (``"format":
    "puppetcam.shots-truth"``: per shot the true angles, view, exact and noisy marker pixels, and what moved).

    suffix : ".png" (lossless) or ".jpg" (at ``jpeg_quality``: a tenth of the bytes, what a webcam snapshot is)
    calibrations : also write each camera's true intrinsics as ``<camera id>.calib.yaml`` (OpenCV FileStorage, as
        synthetic sessions carry ``camN.calib.yaml``), named in ``truth.json``; False for folders whose parent
        holds the calibration (the shots sample)
    calib_dir : also write them there as ``<folder name>_<camera id>.yaml`` (as ``synth --calib-dir`` does for
        sessions)
    Returns the folder."""
    import json
    from pathlib import Path

    import cv2

    from ..fileio import atomic_write_text
    from ..model.kinematics import angles_from_pose

    if suffix not in (".png", ".jpg"):
        raise ValueError(f"suffix must be '.png' or '.jpg', got {suffix!r}")
    folder = Path(folder)
    if folder.exists() and any(folder.iterdir()) and not overwrite:
        raise FileExistsError(f"{folder} is not empty; pass overwrite to replace its shots")
    folder.mkdir(parents=True, exist_ok=True)
    images, visible = render_shots(puppet, synthetic, rng)
    entries = []
    for n, (image, shot) in enumerate(zip(images, synthetic.shot_set)):
        name = f"shot{n + 1:02d}{suffix}"
        params = [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)] if suffix == ".jpg" else []
        if not cv2.imwrite(str(folder / name), image, params):
            raise OSError(f"could not write {folder / name}")
        cam, view = shot.intrinsics, synthetic.views[n]
        entries.append({"image": name, "camera": shot.camera_id, "width": cam.width, "height": cam.height,
                        "K": cam.K.tolist(), "dist": cam.dist.tolist(),
                        "angles_rad": angles_from_pose(puppet, synthetic.poses[n]).tolist(),
                        "R_cam_from_root": view.R_cam_from_root.tolist(),
                        "t_cam_from_root": view.t_cam_from_root.tolist(),
                        "azimuth_deg": float(synthetic.azimuth_deg[n]),
                        "projections_px": np.where(np.isfinite(synthetic.clean_px[n]), synthetic.clean_px[n],
                                                   None).tolist(),
                        "visible": [bool(v) for v in visible[n]]})
    doc = {"format": TRUTH_FORMAT, "version": TRUTH_VERSION, "puppet": puppet.name,
           "markers": list(puppet.marker_names), "moved_joint": synthetic.moved_joint,
           "moved_markers": list(synthetic.moved_markers), "moved_before_shot": synthetic.moved_before + 1
           if synthetic.moved_joint else None, "shots": entries}
    if calibrations or calib_dir is not None:
        from ..calibration.yaml_io import intrinsics_yaml
        from .session import FIXED_TIME

        cams = {}
        for shot in synthetic.shot_set:
            cams.setdefault(shot.camera_id, shot.intrinsics)
        names = {}
        for cid, cam in cams.items():
            text = intrinsics_yaml(cam, camera_name=f"synthetic {cid}", calibration_time=FIXED_TIME)
            if calibrations:
                names[cid] = f"{cid}.calib.yaml"
                atomic_write_text(folder / names[cid], text)
            if calib_dir is not None:
                Path(calib_dir).mkdir(parents=True, exist_ok=True)
                atomic_write_text(Path(calib_dir) / f"{folder.name}_{cid}.yaml", text)
        if names:
            doc["calibrations"] = names
    atomic_write_text(folder / "truth.json", json.dumps(doc, indent=1) + "\n")
    return folder
