"""Seeded synthetic pose problems with ground truth: random poses, cameras around the puppet, noisy points.

Also reads and writes a problem (pose plus camera configuration) as a versioned JSON file, the way the
paper's experiments were set up. The world frame here is the figure's root frame at rest: y up.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..calibration.sanity import read_intrinsics
from ..fields import FieldReader
from ..fileio import atomic_write_text, read_json
from ..model.camera import Intrinsics
from ..model.kinematics import Pose, Skeleton, angles_from_pose, pose_from_angles
from ..model.puppet import Puppet
from ..model.views import View

FORMAT = "puppetcam.problem"
VERSION = 1
MAX_FILE_BYTES = 16 * 2**20
MAX_CAMERAS = 64
MAX_ANGLE_RAD = 4 * math.pi  # saved angles lie in [-pi, pi]; a hand-written file may unwrap them once
MAX_DISTANCE_M = 1e4
MAX_PIXEL = 1e6  # a measured point may lie outside the image, not a million pixels away


@dataclass(frozen=True)
class SyntheticProblem:
    """Ground truth and measurements of one frame-set.

    points_px : (C, M, 2) noisy measured pixels, NaN where missing; clean_px : (C, M, 2) exact projections
    azimuth_deg, elevation_deg : (C,) where each camera stands around the figure
    """

    pose: Pose
    views: tuple
    cameras: tuple
    points_px: np.ndarray
    clean_px: np.ndarray
    azimuth_deg: np.ndarray
    elevation_deg: np.ndarray

    def separation_deg(self, a=0, b=1):
        """Angle between the viewing directions of cameras a and b, degrees."""
        za = self.views[a].R_cam_from_root[2]
        zb = self.views[b].R_cam_from_root[2]
        return math.degrees(math.acos(max(-1.0, min(1.0, float(za @ zb)))))


def random_pose(puppet: Puppet, rng: np.random.Generator, *, scale=1.0) -> Pose:
    """A pose with every DOF drawn uniformly within its limits (``scale`` < 1 shrinks ranges about their middle)."""
    angles = []
    for j in puppet.joints:
        for lo, hi in j.limits:
            mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * scale
            angles.append(rng.uniform(mid - half, mid + half))
    return pose_from_angles(puppet, np.array(angles))


def look_at(position, target, up=(0.0, 1.0, 0.0)):
    """OpenCV camera (x right, y down, z forward) at ``position`` looking at ``target``: View of the world."""
    position = np.asarray(position, float)
    z = np.asarray(target, float) - position
    z /= np.linalg.norm(z)
    x = np.cross(-np.asarray(up, float), z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    return View(R, -R @ position)


def pinhole(width=640, height=480, focal_px=600.0):
    K = np.array([[focal_px, 0.0, (width - 1) / 2.0], [0.0, focal_px, (height - 1) / 2.0], [0.0, 0.0, 1.0]])
    return Intrinsics(K, np.zeros(5), width, height)


def project_points(puppet: Puppet, pose: Pose, views, cameras):
    """Exact pixel projections (C, M, 2) of the pose's markers, NaN outside the image or behind the camera."""
    P = Skeleton(puppet).marker_positions(pose.R_local)
    out = []
    for view, cam in zip(views, cameras):
        X = P @ view.R_cam_from_root.T + view.t_cam_from_root
        px = cam.project(X)
        inside = (px[:, 0] >= 0) & (px[:, 0] <= cam.width - 1) & (px[:, 1] >= 0) & (px[:, 1] <= cam.height - 1)
        px[~inside] = np.nan
        out.append(px)
    return np.stack(out)


def make_problem(puppet: Puppet, rng: np.random.Generator, *, n_cameras=2, noise_px=0.5, missing=0.0,
                 width=640, height=480, focal_px=600.0, elevation_deg=20.0, distance_heights=(2.0, 3.0),
                 pose=None) -> SyntheticProblem:
    """A random problem: pose within limits, cameras at random azimuths and elevations within
    +-``elevation_deg``, ``distance_heights`` figure heights away, looking at the figure's middle; Gaussian
    pixel noise and a fraction ``missing`` of markers dropped at random."""
    pose = random_pose(puppet, rng) if pose is None else pose
    h = puppet.height_m
    target = np.array([0.0, 0.0, 0.0]) + rng.normal(0.0, 0.03 * h, 3)
    az = rng.uniform(0.0, 360.0, n_cameras)
    el = rng.uniform(-elevation_deg, elevation_deg, n_cameras)
    views, cameras = [], []
    for a, e in zip(np.radians(az), np.radians(el)):
        d = rng.uniform(*distance_heights) * h
        position = target + d * np.array([math.cos(e) * math.sin(a), math.sin(e), math.cos(e) * math.cos(a)])
        views.append(look_at(position, target))
        cameras.append(pinhole(width, height, focal_px))
    clean = project_points(puppet, pose, views, cameras)
    noisy = clean + rng.normal(0.0, noise_px, clean.shape)
    if missing > 0:
        drop = rng.random(clean.shape[:2]) < missing
        noisy[drop] = np.nan
    return SyntheticProblem(pose, tuple(views), tuple(cameras), noisy, clean, az, el)


def perturb(puppet: Puppet, problem: SyntheticProblem, rng, *, joint_deg=5.0, view_deg=2.0, view_t_frac=0.03):
    """The warm start of the benchmark: truth with each joint turned by ``joint_deg`` about a random axis and
    each view by ``view_deg`` and moved by ``view_t_frac`` of the figure's height. Returns (pose, views)."""
    from ..model.rotations import matrix_from_axis_angle

    def rand_rot(deg):
        axis = rng.normal(size=3)
        return matrix_from_axis_angle(axis / np.linalg.norm(axis), math.radians(deg))

    R = np.array(problem.pose.R_local)
    hinge = np.array(problem.pose.hinge_angle)
    for i, j in enumerate(puppet.joints):
        if j.dof == "ball":
            R[i] = R[i] @ rand_rot(joint_deg)
        elif j.dof == "hinge":
            hinge[i] += math.radians(joint_deg) * rng.choice([-1.0, 1.0])
            R[i] = matrix_from_axis_angle(j.axis, hinge[i])
    views = []
    for v in problem.views:
        d = rng.normal(size=3)
        d *= view_t_frac * puppet.height_m / np.linalg.norm(d)
        views.append(View(rand_rot(view_deg) @ v.R_cam_from_root, v.t_cam_from_root + d))
    return Pose(R, hinge), tuple(views)


def problem_document(puppet: Puppet, problem: SyntheticProblem):
    """The file-shaped dictionary of a problem (what :func:`save_problem` writes)."""
    return {
        "format": FORMAT, "version": VERSION, "puppet": puppet.name,
        "angles_rad": angles_from_pose(puppet, problem.pose).tolist(),
        "cameras": [{"K": cam.K.tolist(), "dist": cam.dist.tolist(), "width": cam.width, "height": cam.height,
                     "R_cam_from_root": v.R_cam_from_root.tolist(), "t_cam_from_root": v.t_cam_from_root.tolist()}
                    for cam, v in zip(problem.cameras, problem.views)],
        "points_px": np.where(np.isfinite(problem.points_px), problem.points_px, None).tolist(),
    }


def save_problem(path, puppet: Puppet, problem: SyntheticProblem):
    """Write the pose, cameras and measurements as JSON (``"format": "puppetcam.problem"``), atomically."""
    atomic_write_text(path, json.dumps(problem_document(puppet, problem), indent=1, allow_nan=False) + "\n")


def load_problem(path, puppet: Puppet) -> SyntheticProblem:
    """Read a problem file; the pose and cameras are the ground truth, ``points_px`` the measurements.
    Without ``points_px`` (or with null) the exact projections are used. FileFormatError names the file and
    the field of any problem: every number is checked for type, range and finiteness."""
    path = Path(path)
    r = FieldReader(path)
    doc = read_json(path, what="problem file", max_bytes=MAX_FILE_BYTES)
    r.header(doc, FORMAT, VERSION)
    r.string(doc, "puppet", default="", max_len=200)
    angles = r.array(doc, "angles_rad", shape=(puppet.n_internal,), lo=-MAX_ANGLE_RAD, hi=MAX_ANGLE_RAD)
    with r.checking("angles_rad"):
        pose = pose_from_angles(puppet, angles)
    cams, views = [], []
    for c, entry in enumerate(r.list(doc, "cameras", min_len=1, max_len=MAX_CAMERAS)):
        where = f"cameras[{c}]"
        cams.append(read_intrinsics(r, entry, where, calibrated=None))
        views.append(View(r.rotation(entry, "R_cam_from_root", where),
                          r.array(entry, "t_cam_from_root", where, shape=(3,), lo=-MAX_DISTANCE_M,
                                  hi=MAX_DISTANCE_M)))
    clean = project_points(puppet, pose, views, cams)
    points = r.array(doc, "points_px", shape=(len(cams), len(puppet.marker_joints), 2), nullable=True,
                     lo=-MAX_PIXEL, hi=MAX_PIXEL, default=clean)
    az = np.array([math.degrees(math.atan2(-v.R_cam_from_root[2, 0], -v.R_cam_from_root[2, 2])) for v in views])
    el = np.zeros(len(views))
    return SyntheticProblem(pose, tuple(views), tuple(cams), points, clean, az, el)
