"""Synthetic sessions for measuring a puppet from itself: an unknown puppet (bones scaled +-``spread``, markers off
the joint centres on the limbs' surface), cameras of unknown field of view (50-85 degrees), and varied held poses
(half from the bundled real-motion clips, half random within the joint limits), each seen by a rig of cameras once
or by one camera in several shots (the figure turned between them), projected with Gaussian pixel noise.

The truth (:func:`puppetcam.synth.proportions.random_puppet`) is projected by the model's own forward kinematics
(:class:`puppetcam.model.Skeleton`: ``marker = origin + R_world @ offset``), not by the self-calibration's.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..model.kinematics import Skeleton, angles_from_pose
from ..model.puppet import Puppet
from ..model.rotations import matrix_from_axis_angle
from .clips import real_clips
from .motion import clip_to_limits
from .problems import random_pose
from .proportions import HFOV_RANGE_DEG, random_puppet, unknown_focal_intrinsics



@dataclass(frozen=True)
class SelfcalSession:
    """points : per frame-set (S, C, M, 2) pixels, NaN unseen; truth : the true Puppet (format 2, with marker
    offsets); cameras : true Intrinsics; R_rig, t_rig : (C, 3, 3), (C, 3) camera from rig (camera 0's frame);
    angles : per frame-set the true DOFs; R_root, t_root : per frame-set (S, 3, 3), (S, 3) root in the rig."""

    points: tuple
    truth: Puppet
    cameras: tuple
    R_rig: np.ndarray
    t_rig: np.ndarray
    angles: tuple
    R_root: tuple
    t_root: tuple
    R_cam0_from_world: np.ndarray = None
    t_cam0_from_world: np.ndarray = None
    coverage: tuple = None  # per frame-set (S, C, M) the detections' rim coverage (rendered sessions), else None


def _look(position, target):
    z = target - position
    z /= np.linalg.norm(z)
    x = np.cross([0.0, -1.0, 0.0], z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z])


def held_poses(puppet: Puppet, rng, count, *, real_fraction=0.5, scale=0.7):
    """``count`` DOF vectors: a share from the bundled real-motion clips (random frames), the rest random within
    the limits (ranges shrunk to 70 %)."""
    clips = real_clips(puppet, 10.0)
    out = []
    for k in range(count):
        if rng.random() < real_fraction:
            clip = clips[rng.integers(len(clips))]
            pose = clip.poses[rng.integers(clip.frames)]
            out.append(angles_from_pose(puppet, pose))
        else:
            out.append(clip_to_limits(puppet, angles_from_pose(puppet, random_pose(puppet, rng, scale=scale))))
    return out


def selfcal_session(base: Puppet, rng: np.random.Generator, *, frame_sets=20, cameras=2, shots=1, noise_px=0.5,
                    truth: Puppet | None = None, poses=None, symmetric=True, spread=0.2,
                    hfov_deg=HFOV_RANGE_DEG, like: SelfcalSession | None = None) -> SelfcalSession:
    """A seeded session of ``frame_sets`` held poses of a random puppet (or ``truth``), each seen by ``cameras``
    cameras ``shots`` times (the figure turned 35-55 degrees about its vertical between shots).

    poses : optional list of DOF vectors to use instead of :func:`held_poses`.
    like : another session whose cameras and rig to keep (held-out poses seen by the same cameras).
    """
    from ..model.kinematics import pose_from_angles

    truth = truth or random_puppet(base, rng, spread=spread, symmetric=symmetric)
    skel = Skeleton(truth)
    h = truth.height_m
    if like is None:
        cams = tuple(unknown_focal_intrinsics(rng, hfov_deg=hfov_deg) for _ in range(cameras))
        # rig: cameras on an arc in front of the figure, looking at it; the figure fills about 70 % of the image height
        vfov = min(2 * math.atan(0.5 * c.height / c.K[1, 1]) for c in cams)
        dist = 1.3 * h / (2 * math.tan(vfov / 2))
        target = np.zeros(3)
        spread_az = rng.uniform(50, 90) if cameras > 1 else 0.0
        az = np.linspace(-spread_az / 2, spread_az / 2, cameras) + rng.uniform(-15, 15)
        R_w, t_w = [], []
        for a in np.radians(az):
            e = math.radians(rng.uniform(5, 20))
            pos = dist * rng.uniform(0.95, 1.1) * np.array([math.cos(e) * math.sin(a), math.sin(e),
                                                             math.cos(e) * math.cos(a)])
            R = _look(pos, target)
            R_w.append(R)
            t_w.append(-R @ pos)
        R_w, t_w = np.array(R_w), np.array(t_w)
        # the rig frame is camera 0's: X_c = R_c R_0^T (X_0 - t_0) + t_c
        R_rig = np.einsum("cij,kj->cik", R_w, R_w[0])
        t_rig = t_w - np.einsum("cij,j->ci", R_rig, t_w[0])
    else:
        cams, R_rig, t_rig = like.cameras, like.R_rig, like.t_rig
        R_w, t_w = like.R_cam0_from_world[None], like.t_cam0_from_world[None]
    angles = poses if poses is not None else held_poses(truth, rng, frame_sets)
    points, R_roots, t_roots = [], [], []
    for a in angles:
        pose = pose_from_angles(truth, a)
        P = skel.marker_positions(pose.R_local)
        yaw0 = rng.uniform(-60, 60)
        per_shot = np.empty((shots, cameras, len(P), 2))
        Rr, tr = [], []
        for s in range(shots):
            yaw = math.radians(yaw0 + s * rng.uniform(35, 55) * (1 if s % 2 else -1) * 1.0)
            tilt = matrix_from_axis_angle(np.array([1.0, 0, 0]), math.radians(rng.normal(0, 8)))
            R_world_root = matrix_from_axis_angle(np.array([0, 1.0, 0]), yaw) @ tilt
            t_world_root = rng.normal(0, 0.06 * h, 3)
            # root in camera 0's (the rig's) frame
            R_root = R_w[0] @ R_world_root
            t_root = R_w[0] @ t_world_root + t_w[0]
            Rr.append(R_root)
            tr.append(t_root)
            for c, cam in enumerate(cams):
                X = (P @ R_root.T + t_root) @ R_rig[c].T + t_rig[c]
                px = cam.project(X)
                px = px + rng.normal(0, noise_px, px.shape)
                inside = (px[:, 0] >= 0) & (px[:, 0] <= cam.width - 1) & (px[:, 1] >= 0) & (px[:, 1] <= cam.height - 1)
                px[~inside] = np.nan
                per_shot[s, c] = px
        points.append(per_shot)
        R_roots.append(np.array(Rr))
        t_roots.append(np.array(tr))
    return SelfcalSession(points=tuple(points), truth=truth, cameras=cams, R_rig=R_rig, t_rig=t_rig,
                          angles=tuple(np.asarray(a) for a in angles), R_root=tuple(R_roots), t_root=tuple(t_roots),
                          R_cam0_from_world=R_w[0], t_cam0_from_world=t_w[0])


def camera_views(session: SelfcalSession):
    """Every picture of ``session``, in order: (frame-set, shot, camera, the figure's Pose, the camera's View of its
    root)."""
    from ..model.kinematics import pose_from_angles
    from ..model.views import View

    for f, (angles, R_roots, t_roots) in enumerate(zip(session.angles, session.R_root, session.t_root)):
        pose = pose_from_angles(session.truth, angles)
        for s, (R_root, t_root) in enumerate(zip(R_roots, t_roots)):
            for c in range(len(session.cameras)):
                yield f, s, c, pose, View(session.R_rig[c] @ R_root, session.R_rig[c] @ t_root + session.t_rig[c])


def detected_session(session: SelfcalSession, rng: np.random.Generator, pictures) -> SelfcalSession:
    """``session`` with its points found in ``pictures``, ((frame-set, shot, camera), a clean render (H, W, 3) float
    RGB 0..1) pairs: each through the webcam model (:func:`~puppetcam.synth.disturb.degrade`, drawing on ``rng``)
    and detected with the puppet's own colours. A marker hidden or missed is NaN; the detections' rim coverage
    comes with the points. Pictures it is not given leave their points NaN."""
    from ..markers.detector import MarkerDetector
    from ..markers.profile import default_profile
    from .disturb import Degradation, degrade

    detector = MarkerDetector(default_profile(session.truth), session.truth.marker_names)
    points = [np.full(p.shape, np.nan) for p in session.points]
    coverage = [np.full(p.shape[:3], np.nan) for p in session.points]
    for (f, s, c), rgb in pictures:
        detection = detector.detect(degrade(rgb, rng, Degradation()))
        points[f][s, c], coverage[f][s, c] = detection.points_px, detection.coverage
    return dataclasses.replace(session, points=tuple(points), coverage=tuple(coverage))


def rendered_session(session: SelfcalSession, rng: np.random.Generator, *, look=None) -> SelfcalSession:
    """``session`` with its points found the way a recording's are: every shot of every frame-set drawn by each
    camera as a webcam image (the true puppet with its off-centre markers of their own radii, over a plain,
    lightly textured background, sensor noise) and detected with the puppet's own colours. A marker the figure
    hides from a camera, or the detector misses, is NaN; the rest carry the detector's errors (a partly covered
    marker's centre, its rim) instead of Gaussian noise on every marker. Slow: a render and a detection per image.
    """
    from .disturb import clutter_background
    from .raster import Raster
    from .render import render_figure

    def pictures():
        for f, s, c, pose, view in camera_views(session):
            cam = session.cameras[c]
            raster = Raster(cam.K, cam.width, cam.height)
            background = clutter_background(cam.width, cam.height, rng, clutter=False, texture=True)
            render_figure(raster, session.truth, pose, view, cam, look=look, background_rgb=background)
            yield (f, s, c), raster.colour

    return detected_session(session, rng, pictures())
