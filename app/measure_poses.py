"""The poses Tools > Measure the puppet asks for, and when a held pose is taken (Qt-free).

:data:`GUIDE` is the sequence of poses to hold: each bends the joints whose centres and markers only show when
they turn (elbows, knees, shoulders, hips) and some turn the figure to show its side or back, so the bone lengths,
the markers' depth and the cameras' focal lengths are all constrained (docs/selfcal.md says why). Each is given
for a left limb; the right limb mirrors it (sideways and twist angles negated). :func:`guide_pose` makes a
:class:`puppetcam.model.Pose` of any template puppet from one (joints the puppet lacks are skipped, angles
clipped to its limits), for the wizard's pictures.

:class:`HoldTaker` decides when a frame-set is taken: the markers' pixels stay within ``tolerance`` (a fraction
of the figure's height in the picture) of their running mean for ``min_hold_s``; the frame-set taken is that mean
(less noise than one frame). After a take the puppet must move (leave the tolerance) before the next.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from puppetcam.model.kinematics import Pose
from puppetcam.model.rotations import matrix_from_axis_angle, matrix_from_euler


@dataclass(frozen=True)
class GuidePose:
    """name : a short title; text : what to do; angles : {left-side joint name: degrees}, for a ball joint a dict
    {axis letter: degrees} (Z raises sideways, X swings forward when negative, Y twists), for a hinge a number;
    both : the same on the right side, mirrored; yaw_deg : the figure turned about its vertical (90: its left side
    to the camera)."""

    name: str
    text: str
    angles: dict
    both: bool = True
    yaw_deg: float = 0.0


GUIDE = (
    GuidePose("stand", "Stand the puppet straight, arms a little away from the body.",
              {"l_shoulder": {"Z": 15}}),
    GuidePose("arms out", "Raise both arms sideways to shoulder height.", {"l_shoulder": {"Z": 85}}),
    GuidePose("arms forward", "Both arms forward, elbows bent at a right angle.",
              {"l_shoulder": {"X": -80}, "l_elbow": 90}),
    GuidePose("left arm up", "Left arm straight up, left elbow a little bent; right arm down.",
              {"l_shoulder": {"Z": 150}, "l_elbow": 40}, both=False),
    GuidePose("right arm up", "Right arm straight up, right elbow a little bent; left arm down.",
              {"r_shoulder": {"Z": -150}, "r_elbow": 40}, both=False),
    GuidePose("left knee", "Lift the left knee high, the shin hanging down.",
              {"l_hip": {"X": -80}, "l_knee": 90}, both=False),
    GuidePose("right knee", "Lift the right knee high, the shin hanging down.",
              {"r_hip": {"X": -80}, "r_knee": 90}, both=False),
    GuidePose("step", "A long step: left leg forward, right leg back with its knee bent.",
              {"l_hip": {"X": -40}, "r_hip": {"X": 25}, "r_knee": 60}, both=False),
    GuidePose("twist", "Legs apart; upper arms out, elbows bent, forearms turned up (twist the shoulders).",
              {"l_hip": {"Z": 25}, "l_shoulder": {"Z": 70, "Y": 60}, "l_elbow": 90}),
    GuidePose("left side", "Turn the puppet to show its left side; arms forward, elbows bent.",
              {"l_shoulder": {"X": -60}, "l_elbow": 60}, yaw_deg=90),
    GuidePose("right side", "Turn the puppet to show its right side; knees bent as if sitting.",
              {"l_hip": {"X": -70}, "l_knee": 80}, yaw_deg=-90),
    GuidePose("back", "Turn the puppet's back to the camera; arms up, elbows bent.",
              {"l_shoulder": {"Z": 120}, "l_elbow": 50}, yaw_deg=180),
    GuidePose("crouch", "Crouch: hips and knees bent, arms reaching forward.",
              {"l_hip": {"X": -90}, "l_knee": 110, "l_shoulder": {"X": -90}}),
)


def _mirror_name(name):
    return "r_" + name[2:] if name.startswith("l_") else name


def _settings(guide: GuidePose):
    out = {}
    for name, value in guide.angles.items():
        out[name] = value
        if guide.both and name.startswith("l_"):
            out[_mirror_name(name)] = ({k: (v if k == "X" else -v) for k, v in value.items()}
                                       if isinstance(value, dict) else value)
    return out


def guide_pose(puppet, guide: GuidePose) -> Pose:
    """The pose ``guide`` asks for, on ``puppet`` (joints it lacks skipped, angles clipped to its limits)."""
    n = len(puppet.joints)
    R = np.tile(np.eye(3), (n, 1, 1))
    hinge = np.zeros(n)
    for name, value in _settings(guide).items():
        if name not in puppet.joint_names:
            continue
        i = puppet.index(name)
        j = puppet.joints[i]
        if j.dof == "hinge" and not isinstance(value, dict):
            a = float(np.clip(math.radians(value), *j.limits[0]))
            hinge[i] = a
            R[i] = matrix_from_axis_angle(j.axis, a)
        elif j.dof == "ball" and isinstance(value, dict):
            angles = np.array([math.radians(value.get(axis, 0.0)) for axis in j.euler])
            R[i] = matrix_from_euler(j.euler, np.clip(angles, j.limits[:, 0], j.limits[:, 1]))
    return Pose(R, hinge)


def guide_yaw(guide: GuidePose):
    """The figure's turn about the vertical as a (3, 3) rotation (world y up)."""
    return matrix_from_axis_angle(np.array([0.0, 1.0, 0.0]), math.radians(guide.yaw_deg))


class HoldTaker:
    """Feed it frame-sets of marker pixels with their time; it answers the mean frame-set once a hold lasts.

    tolerance : how far (a fraction of the markers' spread in the picture, at least ``min_px``) every marker may
    wander from its mean; min_hold_s : how long it must stay; min_markers : markers each camera must see.
    After a hold is answered, :attr:`coverage` is the mean rim coverage (C, M) of its detections (NaN where not
    fed or unseen), for :meth:`puppetcam.selfcal.PuppetCalibrator.add`.
    """

    def __init__(self, *, tolerance=0.02, min_px=1.5, min_hold_s=0.6, min_markers=4):
        self.tolerance, self.min_px, self.min_hold_s, self.min_markers = tolerance, min_px, min_hold_s, min_markers
        self.coverage = None
        self.reset()

    def reset(self):
        self._sum = None
        self._cov_sum = None
        self._count = 0
        self._start = None
        self._taken = False  # the current hold was taken: wait for a move

    def _radius(self, pts):
        radius = []
        for c in range(pts.shape[0]):
            seen = pts[c][np.isfinite(pts[c, :, 0])]
            spread = float(np.ptp(seen[:, 1])) if len(seen) else 0.0
            radius.append(max(self.tolerance * spread, self.min_px))
        return np.array(radius)

    def feed(self, points_px, time_s, coverage=None):
        """points_px : (C, M, 2), NaN unseen; coverage : (C, M) the detections' rim coverage, optional. Returns
        the held frame-set (C, M, 2) when a hold has just lasted ``min_hold_s``, else None."""
        pts = np.asarray(points_px, dtype=float)
        cov = np.full(pts.shape[:2], np.nan) if coverage is None else np.asarray(coverage, dtype=float)
        if self._start is not None and time_s < self._start:
            self.reset()  # the source started over
        seen = np.isfinite(pts[..., 0])
        if (seen.sum(axis=1) < self.min_markers).any():
            self.reset()  # a camera lost the figure: no hold
            return None
        if self._sum is not None:
            mean = self._sum / np.maximum(self._count, 1)[..., None]
            same_seen = np.array_equal(seen, self._count > 0)
            dist = np.linalg.norm(pts - mean, axis=-1)
            still = same_seen and bool(np.all(np.nan_to_num(dist) <= self._radius(mean)[:, None]))
            if still:
                self._sum += np.nan_to_num(pts)
                self._cov_sum += cov
                self._count += seen
                if not self._taken and time_s - self._start >= self.min_hold_s:
                    self._taken = True
                    out = self._sum / np.maximum(self._count, 1)[..., None]
                    out[self._count == 0] = np.nan
                    self.coverage = self._cov_sum / np.maximum(self._count, 1)  # NaN where any frame lacked it
                    self.coverage[self._count == 0] = np.nan
                    return out
                return None
            self._taken = False  # it moved: the next hold may be taken
        self._sum = np.nan_to_num(pts)
        self._cov_sum = np.where(seen, cov, 0.0)
        self._count = seen.astype(int)
        self._start = time_s
        return None
