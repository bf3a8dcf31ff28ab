"""The keyframe value: one pose of the puppet at one time, with where the figure stands and how well it fit.

Rotations are stored as unit quaternions ``q_wxyz`` (scalar first, w >= 0), the representation the timeline
interpolates in and the project file stores, so a saved and reloaded key is bit-identical.

**The world frame.** ``root_q_wxyz`` / ``root_t_m`` place the root (pelvis) frame in the animation's world
frame: ``p_world = R(root_q_wxyz) @ p_root + root_t_m``, metres of the puppet. The world is y-up. By default
(:func:`root_placement_from_view`) it is the reference camera's frame turned half a turn about its x axis
(OpenCV's camera has y down and z forward; the world keeps x, has y up and z pointing back at the camera), so
a puppet standing upright in front of a level camera stands upright in the world. A pipeline that knows
better (a floor plane, a rig frame) passes its own ``R_world_from_cam`` and ``t_world_from_cam``.

**Bounds.** A key's time is at most :data:`MAX_TIME_S` (1e6 s, about 11.6 days: no take is longer, and a key at
1e9 s once asked an export for 224 GiB of frames), a hinge angle at most :data:`MAX_HINGE_RAD` (1e6 rad, some
160,000 turns, where float64 still holds the angle to 1e-10 rad and the curves through the keys cannot overflow;
1e300 once broke the BVH export). Both are refused when the key is made, so a project file holding one is refused
by name when it is read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.kinematics import Pose
from ..model.batch_rotations import matrices_from_quaternions, quaternions_from_matrices
from ..model.rotations import check_unit_quaternions
from ..shots.shotset import ShotSet

INTERPOLATIONS = ("stepped", "linear", "smooth")
MAX_TIME_S = 1e6
MAX_HINGE_RAD = 1e6
# the reference camera's frame, turned so y is up (x stays, y and z flip)
R_WORLD_FROM_CAMERA_DEFAULT = np.diag([1.0, -1.0, -1.0])
R_WORLD_FROM_CAMERA_DEFAULT.setflags(write=False)


def _frozen(a, shape, name):
    arr = np.array(a, dtype=float)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Keyframe:
    """One key of the timeline.

    time_s : float in [0, MAX_TIME_S], seconds
    q_wxyz : ndarray, shape (N, 4)        each joint's rotation relative to its rest orientation (identity for
                                           fixed joints), unit quaternions
    hinge_rad : ndarray, shape (N,)       each hinge joint's angle, radians (0 elsewhere), at most MAX_HINGE_RAD
                                           in size; the hinge's quaternion is the rotation by it about its axis
    root_q_wxyz : ndarray, shape (4,)     the root frame's orientation in the world frame (module docstring)
    root_t_m : ndarray, shape (3,)        the root's position in the world frame, metres
    interpolation : how the animation goes from this key to the next: "stepped" (hold this key), "linear"
                    (slerp) or "smooth" (a cubic on the rotation group through the neighbouring keys)
    source_frames : indices of the recording frames the key came from (empty for hand-made keys)
    rms_px : RMS reprojection error of the fit the key came from, NaN when unknown
    joint_std_deg : ndarray, shape (N,)   per joint uncertainty of the fit, degrees; NaN when unknown
    review : why the key wants a look ("" when nothing): the fit check's warnings when a doubtful fit was keyed
    shots : the :class:`~puppetcam.shots.ShotSet` the key was solved from (None: a key of one frame-set), kept so
            the key can be solved again (:func:`puppetcam.pipeline.reshoot.resolve_shots`)
    """

    time_s: float
    q_wxyz: np.ndarray
    hinge_rad: np.ndarray
    root_q_wxyz: np.ndarray
    root_t_m: np.ndarray
    interpolation: str = "smooth"
    source_frames: tuple = ()
    rms_px: float = math.nan
    joint_std_deg: np.ndarray | None = None
    review: str = ""
    shots: ShotSet | None = None

    def __post_init__(self):
        t = self.time_s
        if isinstance(t, bool) or not isinstance(t, (int, float, np.integer, np.floating)) \
                or not 0 <= t <= MAX_TIME_S:  # (NaN fails too)
            raise ValueError(f"time_s must be a number of seconds from 0 to {MAX_TIME_S:g} (about "
                             f"{MAX_TIME_S / 86400:.1f} days), got {t!r}")
        object.__setattr__(self, "time_s", float(t))
        q = np.array(self.q_wxyz, dtype=float)
        if q.ndim != 2 or q.shape[1] != 4 or q.shape[0] < 1:
            raise ValueError(f"q_wxyz must have shape (N, 4), got {q.shape}")
        n = q.shape[0]
        q = check_unit_quaternions(q, name="q_wxyz")
        q.setflags(write=False)
        object.__setattr__(self, "q_wxyz", q)
        hinge = _frozen(self.hinge_rad, (n,), "hinge_rad")
        if not np.all(np.abs(hinge) <= MAX_HINGE_RAD):  # (NaN fails too)
            bad = int(np.argmin(np.abs(hinge) <= MAX_HINGE_RAD))
            raise ValueError(f"hinge_rad must be finite angles of at most {MAX_HINGE_RAD:g} rad in size; joint {bad} "
                             f"has {float(hinge[bad])!r}")
        object.__setattr__(self, "hinge_rad", hinge)
        rq = check_unit_quaternions(_frozen(self.root_q_wxyz, (4,), "root_q_wxyz"), name="root_q_wxyz")
        rq.setflags(write=False)
        object.__setattr__(self, "root_q_wxyz", rq)
        rt = _frozen(self.root_t_m, (3,), "root_t_m")
        if not np.all(np.isfinite(rt)):
            raise ValueError("root_t_m must be finite")
        object.__setattr__(self, "root_t_m", rt)
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"interpolation must be one of {', '.join(INTERPOLATIONS)}; got {self.interpolation!r}")
        frames = tuple(self.source_frames)
        if not all(isinstance(f, (int, np.integer)) and not isinstance(f, bool) for f in frames):
            raise ValueError(f"source_frames must be integers, got {self.source_frames!r}")
        object.__setattr__(self, "source_frames", tuple(int(f) for f in frames))
        rms = self.rms_px
        if isinstance(rms, bool) or not isinstance(rms, (int, float, np.floating)) or rms < 0:
            raise ValueError(f"rms_px must be a number >= 0 or NaN, got {rms!r}")
        object.__setattr__(self, "rms_px", float(rms))
        std = np.full(n, np.nan) if self.joint_std_deg is None else self.joint_std_deg
        object.__setattr__(self, "joint_std_deg", _frozen(std, (n,), "joint_std_deg"))
        if not isinstance(self.review, str):
            raise ValueError(f"review must be a string, got {self.review!r}")
        if self.shots is not None and not isinstance(self.shots, ShotSet):
            raise ValueError(f"shots must be a ShotSet or None, got {type(self.shots).__name__}")

    @property
    def n_joints(self):
        return self.q_wxyz.shape[0]

    @property
    def pose(self) -> Pose:
        """The key's internal pose (rotation matrices from the quaternions)."""
        return Pose(matrices_from_quaternions(self.q_wxyz), np.array(self.hinge_rad))

    @property
    def R_world_from_root(self):
        """ndarray, shape (3, 3)."""
        return matrices_from_quaternions(self.root_q_wxyz)

    def replace(self, **changes):
        """A copy with some fields changed (validated like a new key)."""
        fields = {name: getattr(self, name) for name in self.__dataclass_fields__}
        fields.update(changes)
        return Keyframe(**fields)

    def __eq__(self, other):
        """Exact equality of every field (NaN equal to NaN): the test of an undo or a file round trip."""
        if not isinstance(other, Keyframe):
            return NotImplemented
        return (self.time_s == other.time_s and self.interpolation == other.interpolation
                and self.source_frames == other.source_frames and self.review == other.review
                and self.shots == other.shots
                and (self.rms_px == other.rms_px or (math.isnan(self.rms_px) and math.isnan(other.rms_px)))
                and all(a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
                        for a, b in ((self.q_wxyz, other.q_wxyz), (self.hinge_rad, other.hinge_rad),
                                     (self.root_q_wxyz, other.root_q_wxyz), (self.root_t_m, other.root_t_m),
                                     (self.joint_std_deg, other.joint_std_deg))))

    __hash__ = None


def keyframe_from_pose(time_s, pose: Pose, *, R_world_from_root=None, t_world_from_root=None,
                       interpolation="smooth", source_frames=(), rms_px=math.nan, joint_std_deg=None) -> Keyframe:
    """A key from a :class:`puppetcam.model.Pose` and the root's placement (default: at the world origin, upright).

    R_world_from_root : (3, 3); t_world_from_root : (3,) metres.
    """
    R_root = np.eye(3) if R_world_from_root is None else np.asarray(R_world_from_root, dtype=float)
    t_root = np.zeros(3) if t_world_from_root is None else np.asarray(t_world_from_root, dtype=float)
    if R_root.shape != (3, 3):
        raise ValueError(f"R_world_from_root must have shape (3, 3), got {R_root.shape}")
    R_local = np.asarray(pose.R_local, dtype=float)
    return Keyframe(time_s, quaternions_from_matrices(R_local), np.asarray(pose.hinge_angle, dtype=float),
                    quaternions_from_matrices(R_root), t_root, interpolation, tuple(source_frames), rms_px,
                    joint_std_deg)


def root_placement_from_view(view, *, R_world_from_cam=None, t_world_from_cam=None):
    """The root's placement in the world from its view in the reference camera.

    view : a :class:`puppetcam.model.View` (``X_cam = R_cam_from_root @ p_root + t_cam_from_root``)
    R_world_from_cam : (3, 3), default :data:`R_WORLD_FROM_CAMERA_DEFAULT` (the camera frame with y up);
    t_world_from_cam : (3,), default zeros.
    Returns (R_world_from_root (3, 3), t_world_from_root (3,)).
    """
    Rwc = R_WORLD_FROM_CAMERA_DEFAULT if R_world_from_cam is None else np.asarray(R_world_from_cam, dtype=float)
    twc = np.zeros(3) if t_world_from_cam is None else np.asarray(t_world_from_cam, dtype=float)
    return Rwc @ view.R_cam_from_root, Rwc @ view.t_cam_from_root + twc


def keyframe_from_solve(time_s, result, *, reference_camera=0, R_world_from_cam=None, t_world_from_cam=None,
                        interpolation="smooth", source_frames=()) -> Keyframe:
    """A key from a successful :class:`puppetcam.solve.SolveResult`: its pose, the root placed through the view
    of ``reference_camera`` (see :func:`root_placement_from_view`), its RMS and per-joint uncertainty."""
    if result.pose is None:
        raise ValueError(f"result has no pose to key ({result.message})")
    if not 0 <= reference_camera < len(result.views) or result.views[reference_camera] is None:
        raise ValueError(f"reference_camera {reference_camera} has no view in the solve result")
    R, t = root_placement_from_view(result.views[reference_camera], R_world_from_cam=R_world_from_cam,
                                    t_world_from_cam=t_world_from_cam)
    return keyframe_from_pose(time_s, result.pose, R_world_from_root=R, t_world_from_root=t,
                              interpolation=interpolation, source_frames=source_frames, rms_px=result.rms_px,
                              joint_std_deg=result.joint_std_deg)
