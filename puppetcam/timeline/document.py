"""The timeline document: the puppet's keys sorted by time, evented so that a GUI can observe it.

A :class:`Timeline` is a plain Python object. It changes only through edits (:mod:`puppetcam.timeline.commands`
wraps each in an undoable command); after every change each observer is called with a :class:`TimelineChange`.
Observers must not change the timeline from inside the callback.

Sampling is bounded: at most :data:`MAX_SAMPLES` times at once (evaluating takes about 3.3 kB per sample for the
bundled 15-joint puppet, so half a million samples are some 1.6 GB); more is refused before anything is allocated,
with a message saying how many samples were asked for.
"""

from __future__ import annotations

import bisect
import logging
import math
from dataclasses import dataclass

import numpy as np

from ..events import Observable
from ..model.kinematics import Pose, Skeleton
from ..model.puppet import Puppet
from ..model.batch_rotations import matrices_from_quaternions
from .interpolate import evaluate, key_arrays
from .keyframe import Keyframe

log = logging.getLogger(__name__)

TIME_EPS_S = 1e-6  # two keys closer than this are at the same time
MAX_SAMPLES = 500_000


def _check_sample_count(n, what):
    if not n <= MAX_SAMPLES:
        raise ValueError(f"{what} would be {n:,.0f} samples of the animation; at most {MAX_SAMPLES:,} are evaluated "
                         f"at once (about 3 kB each): sample at a lower rate or a shorter stretch")


@dataclass(frozen=True)
class TimelineChange:
    """What an edit did: ``kind`` (the command's kind, e.g. "insert", "move"), ``text`` (for an undo menu),
    the times of the keys removed and of the keys added, and ``undo`` True when an edit is being reverted."""

    kind: str
    text: str
    removed_times: tuple
    added_times: tuple
    undo: bool = False


@dataclass(frozen=True)
class KeyEdit:
    """A primitive change: remove these keys (exactly these values), then add those. Its inverse swaps them."""

    removed: tuple
    added: tuple

    def inverse(self):
        return KeyEdit(self.added, self.removed)


@dataclass(frozen=True)
class Samples:
    """The animation sampled at regular times.

    times : (F,) seconds; q_wxyz : (F, N, 4) joint rotations; hinge_rad : (F, N);
    root_q_wxyz : (F, 4); root_t_m : (F, 3) (the world frame of :mod:`puppetcam.timeline.keyframe`); fps.
    """

    times: np.ndarray
    q_wxyz: np.ndarray
    hinge_rad: np.ndarray
    root_q_wxyz: np.ndarray
    root_t_m: np.ndarray
    fps: float

    def __len__(self):
        return len(self.times)

    @property
    def R_local(self):
        """(F, N, 3, 3)."""
        return matrices_from_quaternions(self.q_wxyz)

    @property
    def R_world_from_root(self):
        """(F, 3, 3)."""
        return matrices_from_quaternions(self.root_q_wxyz)

    def pose(self, f) -> Pose:
        return Pose(matrices_from_quaternions(self.q_wxyz[f]), np.array(self.hinge_rad[f]))

    def joint_world(self, puppet: Puppet, *, scale=1.0):
        """World positions and orientations of every joint in every frame.

        Returns (R_world (F, N, 3, 3), p_world (F, N, 3)); positions scaled by ``scale`` (rotations are not).
        """
        sk = Skeleton(puppet)
        R_root = self.R_world_from_root
        R_local = self.R_local
        F, N = self.q_wxyz.shape[:2]
        R_out = np.empty((F, N, 3, 3))
        p_out = np.empty((F, N, 3))
        for f in range(F):
            R_w, origin = sk.forward(R_local[f])
            R_out[f] = R_root[f] @ R_w
            p_out[f] = (origin @ R_root[f].T + self.root_t_m[f]) * scale
        return R_out, p_out


class Timeline(Observable):
    """Keys of one puppet's animation, sorted by time, at most one per time (within :data:`TIME_EPS_S`).

    Observable: :meth:`subscribe` gets a :class:`TimelineChange` after every edit."""

    def __init__(self, puppet: Puppet, keys=()):
        super().__init__()
        self.puppet = puppet
        self._hinges = np.array([i for i, j in enumerate(puppet.joints) if j.dof == "hinge"], dtype=int)
        self._axes = np.array([puppet.joints[i].axis for i in self._hinges], dtype=float).reshape(-1, 3)
        self._keys = []
        self._times = []
        self._arrays = None
        for k in sorted(keys, key=lambda k: k.time_s):
            self._check(k)
            self._add(k)

    def use_puppet(self, puppet: Puppet):
        """Animate ``puppet`` from now on: the same joints (names, parents, types, hinge axes) with other
        proportions or marker offsets, a measured figure in place of its template. The keys stay as they are
        (they hold rotations, which do not depend on the bone lengths); the exports take the new lengths.
        ValueError, and nothing changed, when the joints differ."""
        old = self.puppet
        if not isinstance(puppet, Puppet):
            raise ValueError(f"puppet must be a Puppet, got {type(puppet).__name__}")
        same = (len(puppet.joints) == len(old.joints)
                and all((a.name, a.parent, a.dof) == (b.name, b.parent, b.dof) and np.array_equal(a.axis, b.axis)
                        for a, b in zip(puppet.joints, old.joints)))
        if not same:
            raise ValueError(f"puppet {puppet.name!r} has other joints than the timeline's {old.name!r} (names, "
                             "parents, types or hinge axes differ): its keys cannot be kept")
        self.puppet = puppet

    # --- reading -------------------------------------------------------------------------------------------------
    @property
    def keys(self):
        """The keys, sorted by time: a tuple of :class:`Keyframe`."""
        return tuple(self._keys)

    def __len__(self):
        return len(self._keys)

    def __getitem__(self, index):
        return self._keys[index]

    @property
    def times(self):
        """(K,) key times, seconds."""
        return np.array(self._times)

    @property
    def duration_s(self):
        return self._times[-1] - self._times[0] if self._keys else 0.0

    def index_at(self, time_s):
        """Index of the key at ``time_s`` (within :data:`TIME_EPS_S`), or None."""
        i = bisect.bisect_left(self._times, time_s - TIME_EPS_S)
        if i < len(self._times) and abs(self._times[i] - time_s) <= TIME_EPS_S:
            return i
        return None

    def same_keys(self, other):
        """True when ``other`` (a Timeline or a sequence of keys) holds exactly the same keys."""
        theirs = other.keys if isinstance(other, Timeline) else tuple(other)
        return len(theirs) == len(self._keys) and all(a == b for a, b in zip(self._keys, theirs))

    # --- evaluation ----------------------------------------------------------------------------------------------
    def _key_arrays(self):
        if self._arrays is None:
            self._arrays = key_arrays(self._keys, self._hinges, self._axes)
        return self._arrays

    def evaluate(self, times):
        """The animation at ``times`` (F,) seconds, F at most :data:`MAX_SAMPLES`: a :class:`Samples` (its ``fps`` is
        NaN)."""
        _check_sample_count(np.size(times), "evaluating these times")
        q, values = evaluate(self._key_arrays(), times)
        N, H = len(self.puppet.joints), len(self._hinges)
        hinge = np.zeros((q.shape[0], N))
        hinge[:, self._hinges] = values[:, :H]
        return Samples(np.atleast_1d(np.asarray(times, dtype=float)), q[:, :N], hinge, q[:, N], values[:, H:],
                       math.nan)

    def pose_at(self, time_s):
        """(Pose, R_world_from_root (3, 3), root_t_m (3,)) at one time."""
        s = self.evaluate([time_s])
        return s.pose(0), s.R_world_from_root[0], s.root_t_m[0]

    def sample_times(self, fps, *, start_s=None, end_s=None):
        """Regular times from the first key (or ``start_s``) to the last (or ``end_s``), inclusive when it falls on a
        frame: start + f / fps. ValueError for more than :data:`MAX_SAMPLES` times."""
        if isinstance(fps, bool) or not isinstance(fps, (int, float, np.integer, np.floating)) \
                or not math.isfinite(fps) or fps <= 0:
            raise ValueError(f"fps must be a positive number, got {fps!r}")
        if not self._keys:
            raise ValueError("the timeline has no keys to sample")
        for name, value in (("start_s", start_s), ("end_s", end_s)):
            if value is not None and (isinstance(value, bool) or not isinstance(
                    value, (int, float, np.integer, np.floating)) or not math.isfinite(value)):
                raise ValueError(f"{name} must be a finite number of seconds, got {value!r}")
        start = self._times[0] if start_s is None else float(start_s)
        end = self._times[-1] if end_s is None else float(end_s)
        if not end >= start:
            raise ValueError(f"end_s ({end}) must not be before start_s ({start})")
        span = (end - start) * fps
        what = f"sampling {end - start:.6g} s at {fps:g} fps"
        _check_sample_count(span, what)  # before the count is made an int (an overflow to inf fails too)
        n = int(math.floor(span + 1e-6)) + 1
        _check_sample_count(n, what)
        return start + np.arange(n) / fps

    def sample(self, fps: float, *, start_s: float | None = None, end_s: float | None = None) -> Samples:
        """The animation sampled at regular times.

        Parameters
        ----------
        fps : float
            Samples per second.
        start_s, end_s : float, optional
            The span in seconds (default: the first key to the last); see :meth:`sample_times`.

        Returns
        -------
        Samples
            ``times`` (F,), joint rotations ``q_wxyz`` (F, N, 4), ``hinge_rad`` (F, N), the root's
            ``root_q_wxyz`` (F, 4) and ``root_t_m`` (F, 3).

        Examples
        --------
        >>> import puppetcam
        >>> from puppetcam.model import rest_pose
        >>> from puppetcam.timeline import keyframe_from_pose
        >>> puppet = puppetcam.default_puppet()
        >>> timeline = puppetcam.Timeline(puppet, [keyframe_from_pose(0.0, rest_pose(puppet)),
        ...                                        keyframe_from_pose(1.0, rest_pose(puppet))])
        >>> samples = timeline.sample(30)
        >>> len(samples), samples.q_wxyz.shape, float(samples.times[-1])
        (31, (31, 15, 4), 1.0)
        """
        s = self.evaluate(self.sample_times(fps, start_s=start_s, end_s=end_s))
        return Samples(s.times, s.q_wxyz, s.hinge_rad, s.root_q_wxyz, s.root_t_m, float(fps))

    # --- editing (through commands) ------------------------------------------------------------------------------
    def _check(self, key):
        if not isinstance(key, Keyframe):
            raise ValueError(f"a timeline holds Keyframe values, got {type(key).__name__}")
        if key.n_joints != len(self.puppet.joints):
            raise ValueError(f"key at {key.time_s} s has {key.n_joints} joints; puppet {self.puppet.name!r} has "
                             f"{len(self.puppet.joints)}")
        others = np.ones(key.n_joints, dtype=bool)
        others[self._hinges] = False
        if np.any(key.hinge_rad[others] != 0.0):
            raise ValueError(f"key at {key.time_s} s has hinge angles on joints that are not hinges")

    def _add(self, key):
        if self.index_at(key.time_s) is not None:
            raise ValueError(f"there is already a key at {key.time_s:.6f} s")
        i = bisect.bisect_left(self._times, key.time_s)
        self._keys.insert(i, key)
        self._times.insert(i, key.time_s)

    def check_edit(self, edit: KeyEdit):
        """Raise ValueError (and change nothing) when ``edit`` cannot apply to the keys as they are."""
        removed_idx = set()
        for k in edit.removed:
            i = self.index_at(k.time_s)
            if i is None or not self._keys[i] == k or i in removed_idx:
                raise ValueError(f"the key at {k.time_s:.6f} s is not in the timeline as expected")
            removed_idx.add(i)
        remaining = sorted([t for i, t in enumerate(self._times) if i not in removed_idx]
                           + [k.time_s for k in edit.added])
        for k in edit.added:
            self._check(k)
        gaps = np.diff(remaining)
        if len(gaps) and gaps.min() <= TIME_EPS_S:
            t = remaining[int(np.argmin(gaps))]
            raise ValueError(f"the edit would put two keys at {t:.6f} s")

    def apply(self, edit: KeyEdit, *, kind, text, undo=False):
        """Apply a primitive edit (all or nothing) and notify the observers. Commands call this."""
        self.check_edit(edit)
        for k in edit.removed:
            i = self.index_at(k.time_s)
            del self._keys[i]
            del self._times[i]
        for k in edit.added:
            self._add(k)
        self._arrays = None
        change = TimelineChange(kind, text, tuple(k.time_s for k in edit.removed),
                                tuple(k.time_s for k in edit.added), undo)
        log.debug("timeline %s: %s", "undo" if undo else "do", text)
        return self._emit(change)
