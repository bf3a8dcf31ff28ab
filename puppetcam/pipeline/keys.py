"""Which solved frames become keyframes: every frame, every Nth, or one per hold.

Hold detection is how an animator works with a puppet: pose it, hold it still for a moment, move it on. A
hold is a run of frames whose markers all stay within a small distance of the run's mean position (in the
reference camera's frame, so moving the whole figure counts as moving); it becomes one key, timed at the
middle of the hold, with the pose of its best-fitting frame. Selectors are fed frame by frame and keep only
running sums and one candidate, so memory stays flat however long a hold or a recording is.

A selector given ``review`` (a function FrameFit -> str, :func:`puppetcam.pipeline.review.reviewer`) gives each
key the review note of the frame it was made from, as the app does for a doubtful fit it keys.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.kinematics import Skeleton
from ..model.puppet import Puppet
from ..timeline import keyframe_from_solve
from .framefit import FrameFit

MODES = ("every", "nth", "holds")


class EveryNth:
    """A key on every ``n``-th solved frame (n = 1: motion capture), counting frames, not solves."""

    def __init__(self, n=1, *, reference_camera=0, review=None):
        if not (isinstance(n, int) and n >= 1):
            raise ValueError(f"n must be a positive integer, got {n!r}")
        self.n = n
        self.reference_camera = reference_camera
        self.review = review

    def feed(self, fit: FrameFit):
        if fit.failed or fit.index % self.n or fit.result.views[self.reference_camera] is None:
            return []
        mode = "linear" if self.n == 1 else "smooth"
        return [_reviewed(keyframe_from_solve(fit.time_s, fit.result, reference_camera=self.reference_camera,
                                              interpolation=mode, source_frames=(fit.index,)), fit, self.review)]

    def finish(self):
        return []


@dataclass
class _Run:
    start_s: float
    end_s: float
    total: np.ndarray  # (M, 3) sum of marker positions
    count: int
    best: FrameFit


class HoldKeys:
    """One key per hold of at least ``min_hold_s`` during which every marker stays within ``tolerance`` (a
    fraction of the figure's height) of its mean. Failed frames inside a hold neither break nor extend it."""

    def __init__(self, puppet: Puppet, *, tolerance=0.02, min_hold_s=0.3, reference_camera=0, review=None):
        if not tolerance > 0 or not min_hold_s > 0:
            raise ValueError(f"tolerance and min_hold_s must be positive, got {tolerance}, {min_hold_s}")
        self.skel = Skeleton(puppet)
        self.radius_m = tolerance * puppet.height_m
        self.min_hold_s = min_hold_s
        self.reference_camera = reference_camera
        self.review = review
        self._run = None

    def _markers(self, fit):
        view = fit.result.views[self.reference_camera]
        return self.skel.marker_positions(fit.result.pose.R_local) @ view.R_cam_from_root.T + view.t_cam_from_root

    def feed(self, fit: FrameFit):
        if fit.failed or fit.result.views[self.reference_camera] is None:
            return []
        X = self._markers(fit)
        run = self._run
        if run is not None and np.linalg.norm(X - run.total / run.count, axis=1).max() <= self.radius_m:
            run.total += X
            run.count += 1
            run.end_s = fit.time_s
            if fit.result.rms_px < run.best.result.rms_px:
                run.best = fit
            return []
        keys = self.finish()
        self._run = _Run(fit.time_s, fit.time_s, X.copy(), 1, fit)
        return keys

    def finish(self):
        """Close the current run; returns its key if it was a hold."""
        run, self._run = self._run, None
        if run is None or run.end_s - run.start_s < self.min_hold_s:
            return []
        time = 0.5 * (run.start_s + run.end_s)
        return [_reviewed(keyframe_from_solve(time, run.best.result, reference_camera=self.reference_camera,
                                              interpolation="smooth", source_frames=(run.best.index,)),
                          run.best, self.review)]


def _reviewed(key, fit, review):
    note = review(fit) if review is not None else ""
    return key.replace(review=note) if note else key


def key_selector(mode, puppet: Puppet, *, nth=10, review=None, **hold_options):
    """The selector for ``mode`` (one of MODES); ``review`` gives each key its review note (see the module)."""
    if mode == "every":
        return EveryNth(1, review=review)
    if mode == "nth":
        return EveryNth(nth, review=review)
    if mode == "holds":
        return HoldKeys(puppet, review=review, **hold_options)
    raise ValueError(f"keys must be one of {', '.join(MODES)}, got {mode!r}")
