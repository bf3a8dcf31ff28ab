"""DeepMimic motion clips: reader, forward kinematics of the DeepMimic humanoid, and retargeting onto the puppet.

A clip is JSON ``{"Loop": ..., "Frames": [[44 numbers], ...]}``; each row holds the frame's duration (s), the
root (pelvis) position x, y, z (metres), then unit quaternions (w, x, y, z) of the ball joints and angles
(radians) of the hinges, in :data:`JOINTS` order: root (its world orientation), chest, neck, right hip, right
knee, right ankle, right shoulder, right elbow, left hip, left knee, left ankle, left shoulder, left elbow.
Every rotation is local, relative to the parent joint's frame.

The humanoid's frame at rest (checked by forward kinematics on ``walk.txt``): x forward, y up, z to the
figure's right (so its left is -z); arms hang down, legs are straight; hinges (knees, elbows) turn about their
local z, knees bend backwards with negative angles, elbows forwards with positive ones. The puppet's frame is
x left, y up, z forward: :data:`R_PUPPET_FROM_DEEPMIMIC` maps one onto the other, so a humanoid facing +x
faces the puppet's cameras (+z).

Data credit: :data:`DEEPMIMIC_CREDIT`.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from .. import FileFormatError
from ..model.puppet import Puppet
from .motion import PuppetMotion
from .retarget import motion_from_positions

DEEPMIMIC_CREDIT = ("Motion clips from DeepMimic (X. B. Peng, P. Abbeel, S. Levine, M. van de Panne, "
                    "\"DeepMimic: Example-Guided Deep Reinforcement Learning of Physics-Based Character "
                    "Skills\", SIGGRAPH 2018), as distributed in pybullet_data (zlib licence); their source "
                    "motion capture is from the CMU and SFU motion-capture databases.")

# The humanoid: joint -> (parent, offset from the parent in its frame at rest, metres, kind). Offsets are the
# AttachX/Y/Z of data/characters/humanoid3d.txt in the DeepMimic repository (github.com/xbpeng/DeepMimic); the
# pybullet_data humanoid/humanoid.urdf carries the same numbers scaled by 4 and gives the hinges' axis as z.
_HUMANOID = {
    "root": (None, (0.0, 0.0, 0.0), "ball"),
    "chest": ("root", (0.0, 0.236151, 0.0), "ball"),
    "neck": ("chest", (0.0, 0.223894, 0.0), "ball"),
    "right_hip": ("root", (0.0, 0.0, 0.084887), "ball"),
    "right_knee": ("right_hip", (0.0, -0.421546, 0.0), "hinge"),
    "right_ankle": ("right_knee", (0.0, -0.409870, 0.0), "ball"),
    "right_shoulder": ("chest", (-0.02405, 0.24350, 0.18311), "ball"),
    "right_elbow": ("right_shoulder", (0.0, -0.274788, 0.0), "hinge"),
    "left_hip": ("root", (0.0, 0.0, -0.084887), "ball"),
    "left_knee": ("left_hip", (0.0, -0.421546, 0.0), "hinge"),
    "left_ankle": ("left_knee", (0.0, -0.409870, 0.0), "ball"),
    "left_shoulder": ("chest", (-0.02405, 0.24350, -0.18311), "ball"),
    "left_elbow": ("left_shoulder", (0.0, -0.274788, 0.0), "hinge"),
}
JOINTS = tuple(_HUMANOID)
# points without a degree of freedom: the wrists (fixed joints of humanoid3d.txt) and the centre of the head
# sphere (the neck body's AttachY in the same file)
_END_POINTS = {
    "right_wrist": ("right_elbow", (0.0, -0.258947, 0.0)),
    "left_wrist": ("left_elbow", (0.0, -0.258947, 0.0)),
    "head": ("neck", (0.0, 0.175, 0.0)),
}
POINTS = JOINTS + tuple(_END_POINTS)
ROW_LENGTH = 4 + sum(4 if kind == "ball" else 1 for _, _, kind in _HUMANOID.values())  # 44

# the direction (in the upper limb's frame) the lower limb swings as the hinge bends within its range:
# Rz(a) (0, -1, 0) = (sin a, -cos a, 0), knees range over [-pi, 0] and elbows over [0, pi] (humanoid3d.txt)
_BEND = {"right_knee": (-1.0, 0.0, 0.0), "left_knee": (-1.0, 0.0, 0.0),
         "right_elbow": (1.0, 0.0, 0.0), "left_elbow": (1.0, 0.0, 0.0)}

# puppet axes (x left, y up, z forward) from the humanoid's (x forward, y up, z right)
R_PUPPET_FROM_DEEPMIMIC = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])

DEEPMIMIC_LIMBS = {
    "l_shoulder": ("left_shoulder", "left_elbow", "left_wrist"),
    "r_shoulder": ("right_shoulder", "right_elbow", "right_wrist"),
    "l_hip": ("left_hip", "left_knee", "left_ankle"),
    "r_hip": ("right_hip", "right_knee", "right_ankle"),
}

# a quaternion's rotation is that of q / |q|; several bundled clips hold hand-edited keys whose norm is off by
# up to 42 %, so the reader normalises and rejects only norms that suggest a corrupted row
_QUAT_NORM_RANGE = (0.5, 1.5)


@dataclass(frozen=True)
class DeepMimicClip:
    """One clip of the DeepMimic humanoid.

    name : the file's stem; loop : the file's "Loop" value ("wrap", "none", ...);
    times_s : ndarray, shape (F,), start time of each frame (0 first, increasing);
    root_position_m : ndarray, shape (F, 3), the pelvis in the world (y up);
    R_local : ndarray, shape (F, J, 3, 3), per :data:`JOINTS` entry its rotation relative to the parent (the
    root's is its world orientation; a hinge's is its turn about local z);
    hinge_angle : ndarray, shape (F, J), radians, zero for ball joints.
    """

    name: str
    loop: str
    times_s: np.ndarray
    root_position_m: np.ndarray
    R_local: np.ndarray
    hinge_angle: np.ndarray

    def __post_init__(self):
        for arr in (self.times_s, self.root_position_m, self.R_local, self.hinge_angle):
            arr.setflags(write=False)

    @property
    def frames(self):
        return len(self.times_s)

    @property
    def duration_s(self):
        return float(self.times_s[-1])

    def rotation(self, joint):
        """Local rotations of ``joint`` (a :data:`JOINTS` name): ndarray, shape (F, 3, 3)."""
        return self.R_local[:, _joint_index(joint)]

    def world(self):
        """Forward kinematics: positions of every :data:`POINTS` entry in the clip's world frame (x forward,
        y up, z right at rest; metres), ndarray, shape (F, len(POINTS), 3)."""
        return self.world_frames()[1]

    def world_frames(self):
        """Forward kinematics: world rotations of the :data:`JOINTS`, ndarray, shape (F, J, 3, 3), and world
        positions of the :data:`POINTS`, ndarray, shape (F, len(POINTS), 3), in the clip's world frame."""
        n = self.frames
        R_world = np.zeros((n, len(JOINTS), 3, 3))
        P = np.zeros((n, len(POINTS), 3))
        for j, (parent, offset, _) in enumerate(_HUMANOID.values()):
            if parent is None:
                R_world[:, j] = self.R_local[:, j]
                P[:, j] = self.root_position_m
            else:
                p = JOINTS.index(parent)
                R_world[:, j] = R_world[:, p] @ self.R_local[:, j]
                P[:, j] = P[:, p] + R_world[:, p] @ np.asarray(offset)
        for k, (parent, offset) in enumerate(_END_POINTS.values()):
            p = JOINTS.index(parent)
            P[:, len(JOINTS) + k] = P[:, p] + R_world[:, p] @ np.asarray(offset)
        return R_world, P

    def resampled(self, times_s):
        """The clip at ``times_s`` (ndarray, shape (G,), within [0, duration]): positions and hinge angles
        interpolated linearly, rotations by spherical linear interpolation."""
        t = np.clip(np.asarray(times_s, dtype=float), 0.0, self.duration_s)
        if self.frames == 1:
            idx = np.zeros(len(t), dtype=int)
            return DeepMimicClip(self.name, self.loop, t, self.root_position_m[idx], self.R_local[idx],
                                 self.hinge_angle[idx])
        i0 = np.clip(np.searchsorted(self.times_s, t, side="right") - 1, 0, self.frames - 2)
        w = (t - self.times_s[i0]) / (self.times_s[i0 + 1] - self.times_s[i0])
        root = (1 - w)[:, None] * self.root_position_m[i0] + w[:, None] * self.root_position_m[i0 + 1]
        hinge = (1 - w)[:, None] * self.hinge_angle[i0] + w[:, None] * self.hinge_angle[i0 + 1]
        R = np.empty((len(t), len(JOINTS), 3, 3))
        for j in range(len(JOINTS)):
            slerp = Slerp(self.times_s, Rotation.from_matrix(self.R_local[:, j]))
            R[:, j] = slerp(t).as_matrix()
        return DeepMimicClip(self.name, self.loop, t, root, R, hinge)


def _joint_index(joint):
    try:
        return JOINTS.index(joint)
    except ValueError:
        raise ValueError(f"the DeepMimic humanoid has no joint {joint!r}; it has {', '.join(JOINTS)}") from None


def load_deepmimic(path):
    """Read a DeepMimic clip; :class:`puppetcam.FileFormatError` names the file and the frame or field when it
    is malformed (not JSON, no frames, a row of the wrong length, a non-finite number, a non-increasing time,
    a quaternion far from unit length)."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FileFormatError(path, "", "no such DeepMimic clip") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise FileFormatError(path, "", f"not JSON ({exc})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("Frames"), list) or not doc["Frames"]:
        raise FileFormatError(path, "Frames", "must be a non-empty list of frames")
    loop = doc.get("Loop", "none")
    if not isinstance(loop, str):
        raise FileFormatError(path, "Loop", f"must be a string, got {loop!r}")
    rows = []
    for f, row in enumerate(doc["Frames"]):
        if not isinstance(row, list) or len(row) != ROW_LENGTH:
            got = len(row) if isinstance(row, list) else type(row).__name__
            raise FileFormatError(path, f"Frames[{f}]", f"must hold {ROW_LENGTH} numbers, got {got}")
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in row):
            raise FileFormatError(path, f"Frames[{f}]", "holds a non-numeric or non-finite value")
        rows.append(row)
    data = np.array(rows, dtype=float)
    duration = data[:, 0]
    if np.any(duration < 0) or np.any(duration[:-1] <= 0):
        f = int(np.argmax((duration < 0) | np.append(duration[:-1] <= 0, False)))
        raise FileFormatError(path, f"Frames[{f}] duration", f"must be positive, got {duration[f]}")
    n = len(data)
    R = np.empty((n, len(JOINTS), 3, 3))
    hinge = np.zeros((n, len(JOINTS)))
    col = 4
    for j, (name, (_, _, kind)) in enumerate(_HUMANOID.items()):
        if kind == "ball":
            q = data[:, col:col + 4]
            norm = np.linalg.norm(q, axis=1)
            bad = (norm < _QUAT_NORM_RANGE[0]) | (norm > _QUAT_NORM_RANGE[1])
            if np.any(bad):
                f = int(np.argmax(bad))
                raise FileFormatError(path, f"Frames[{f}] {name} quaternion",
                                      f"must be a unit quaternion (w, x, y, z), its norm is {norm[f]:.3g}")
            R[:, j] = Rotation.from_quat(q / norm[:, None], scalar_first=True).as_matrix()
            col += 4
        else:
            hinge[:, j] = data[:, col]
            R[:, j] = Rotation.from_rotvec(np.outer(data[:, col], [0.0, 0.0, 1.0])).as_matrix()
            col += 1
    times = np.concatenate([[0.0], np.cumsum(duration[:-1])])
    return DeepMimicClip(path.stem, loop, times, data[:, 1:4].copy(), R, hinge)


def retarget_deepmimic(puppet: Puppet, clip: DeepMimicClip, *, fps=30.0, speed=1.0, in_place=True) -> PuppetMotion:
    """A :class:`PuppetMotion` from a DeepMimic clip, sampled at ``fps`` playing at ``speed``.

    The clip is resampled first (rotations by slerp), then mapped like a BVH clip
    (:func:`puppetcam.synth.retarget.motion_from_positions`): the torso takes the frame of the hip and shoulder
    lines (so a cartwheel or a roll turns the figure over), limbs follow the humanoid's world-space directions,
    each hinge's bending plane is the humanoid's own (defined even when the limb is straight), hinges take the
    limb angle, every angle is clipped into the puppet's limits, and the root follows the pelvis scaled by leg
    length (``in_place`` removes the straight-line horizontal drift). Label ``deepmimic:<name>``; credit
    :data:`DEEPMIMIC_CREDIT`.
    """
    at, bend = deepmimic_targets(clip, fps=fps, speed=speed)
    return motion_from_positions(puppet, at, DEEPMIMIC_LIMBS, fps=fps, in_place=in_place,
                                 label=f"deepmimic:{clip.name}", bend=bend)


def deepmimic_targets(clip: DeepMimicClip, *, fps=30.0, speed=1.0):
    """What the retargeter follows, sampled at ``fps`` over the clip played at ``speed``, in the puppet's axes
    (x left, y up, z forward at the humanoid's rest; metres).

    Returns ``at``: :data:`POINTS` name -> ndarray, shape (G, 3), positions; and ``bend``: puppet limb joint ->
    ndarray, shape (G, 3), the direction the humanoid's lower limb swings as its hinge bends.
    """
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be a positive number, got {speed!r}")
    count = int(math.floor(clip.duration_s / speed * fps + 1e-9)) + 1
    R_world, P = clip.resampled(np.arange(count) / fps * speed).world_frames()
    M = R_PUPPET_FROM_DEEPMIMIC
    at = {name: P[:, k] @ M.T for k, name in enumerate(POINTS)}
    bend = {}
    for limb, (upper, hinge, _) in DEEPMIMIC_LIMBS.items():
        d = R_world[:, JOINTS.index(upper)] @ np.asarray(_BEND[hinge])
        bend[limb] = d @ M.T
    return at, bend


# ---------------------------------------------------------------- where the clips are

MOTION_DIR_ENV = "PUPPETCAM_MOTION_DIR"
BUNDLED_DIR = Path(__file__).resolve().parent / "data" / "deepmimic"


def deepmimic_dir():
    """The folder of the thirteen clips: ``$PUPPETCAM_MOTION_DIR/deepmimic`` when that variable is set, else
    ``../shared/motion/deepmimic`` beside the repository. FileNotFoundError saying where it looked when absent."""
    env = os.environ.get(MOTION_DIR_ENV)
    if env:
        folder = Path(env) / "deepmimic"
        how = f"${MOTION_DIR_ENV} is {env!r}"
    else:
        folder = Path(__file__).resolve().parents[2].parent / "shared" / "motion" / "deepmimic"
        how = f"set ${MOTION_DIR_ENV} to a folder holding deepmimic/ to look elsewhere"
    if not folder.is_dir():
        raise FileNotFoundError(f"no DeepMimic clip folder at {folder} ({how}); "
                                f"the three bundled clips are in {BUNDLED_DIR}")
    return folder


def deepmimic_clips():
    """Paths of the clips in :func:`deepmimic_dir`, sorted by name: tuple of Path."""
    return tuple(sorted(deepmimic_dir().glob("*.txt")))


def bundled_deepmimic_clips():
    """Paths of the three clips shipped inside the package (walk, kick, punch): tuple of Path."""
    return tuple(sorted(BUNDLED_DIR.glob("*.txt")))


def find_deepmimic_clip(name):
    """The path of the clip called ``name`` (e.g. "kick"): from :func:`deepmimic_dir` when it is there, else
    from the bundled clips. ValueError listing the names found when there is no such clip."""
    try:
        clips = deepmimic_clips()
    except FileNotFoundError:
        clips = ()
    by_name = {p.stem: p for p in bundled_deepmimic_clips()} | {p.stem: p for p in clips}
    if name not in by_name:
        raise ValueError(f"no DeepMimic clip {name!r}; there are {', '.join(sorted(by_name)) or 'none'}")
    return by_name[name]
