"""Fitting one frame-set the tracker's way: cameras that see too little sit out; a fit that leaves found markers
unexplained is fitted again robustly (a Huber loss from the previous pose, then without the markers it does not
explain); a cold fit that failed is tried again without each of a few suspect points; and of a warm and a cold
fit the one that explains more markers wins."""

from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np

from ..model.views import Rig, View
from ..solve import SolverOptions, solve
from ..solve.fitter import failed_result
from ..solve.solver import build_problem
from .framefit import INLIER_PX, inliers

log = logging.getLogger(__name__)

LEAVE_OUT_TRIES = 3  # a failed cold fit is tried again without each of this many suspect points
ROBUST_HUBER_PX = 2.0  # the robust refit's loss: residuals beyond this count linearly, so a wrong blob cannot pull


class FrameSolver:
    """The solves of one tracker: its puppet and cameras, its options, and whether to fit robustly (``recover``)."""

    def __init__(self, puppet, cameras, options: SolverOptions, *, recover=True):
        self.puppet = puppet
        self.cameras = list(cameras)
        self.options = options
        self.warm_options = replace(options, cold_fallback=False)
        self.recover = bool(recover)

    def fit(self, points, previous, rig):
        """(result, points used): solve warm from ``previous`` (cold when None); a fit that leaves found markers
        unexplained is fitted again robustly and without them."""
        options = self.warm_options if previous is not None and self.recover else self.options
        result = self.solve(points, previous, options, rig)
        if not self.recover or not self.doubtful(result, points):
            return result, points
        clean, clean_points = self.robust(points, result, previous, rig)
        if clean and (not result or int(inliers(clean).sum()) >= int(inliers(result).sum())):
            return clean, clean_points
        if previous is None and not result:
            return self.leave_one_out(points, result, rig)
        return result, points

    def leave_one_out(self, points, result, rig):
        """A cold fit that failed, perhaps for one wrong blob (a marker-coloured thing where the marker is hidden):
        fitted again without each of a few suspect points, the first that works kept: the points the failed fit
        left farthest from it, then those farthest from their camera's other points. Returns (result, points)."""
        found = np.isfinite(points[..., 0])
        suspects = []
        if result.pose is not None:
            r = np.where(found, np.nan_to_num(result.residuals_px, nan=0.0), -1.0)
            suspects += [np.unravel_index(k, found.shape) for k in np.argsort(-r, axis=None)[:LEAVE_OUT_TRIES]]
        for c in range(found.shape[0]):
            if found[c].sum() >= 5:
                pts = points[c, found[c]]
                d = np.hypot(*(pts - np.median(pts, axis=0)).T)
                suspects.append((c, np.flatnonzero(found[c])[int(np.argmax(d))]))
        tried = set()
        for c, m in suspects:
            if (c, m) in tried or not found[c, m]:
                continue
            tried.add((c, m))
            trial = points.copy()
            trial[c, m] = np.nan
            fit = self.solve(trial, None, self.options, rig)
            if fit and not self.doubtful(fit, trial):
                return fit, trial
        return result, points

    def robust(self, points, result, previous, rig):
        """A fit with a Huber loss from the previous pose (or from ``result``), then without the markers it
        leaves unexplained: (result, points without them)."""
        seed = previous if previous is not None else (result if result.pose is not None else None)
        if seed is None:
            return result, points
        robust = self.solve(points, seed, replace(self.warm_options, huber_px=ROBUST_HUBER_PX), rig)
        if robust.pose is None:
            return result, points
        r = robust.residuals_px
        bad = np.isfinite(r) & (r > max(INLIER_PX, 4.0 * float(np.nanmedian(r))))
        if not bad.any():
            return self.solve(points, robust, self.warm_options, rig), points
        kept = points.copy()
        kept[bad] = np.nan
        return self.solve(kept, robust, self.warm_options, rig), kept

    def doubtful(self, result, points):
        """A warm fit not to trust: failed, or leaving a found marker unexplained (a wrong blob, or a pose that
        went the wrong way where one camera could not tell: the other camera's view of it disagrees)."""
        if not result:
            return True
        return int(inliers(result).sum()) < int(np.isfinite(points[..., 0]).sum())

    def solve(self, points, previous, options, rig):
        """Solve ``points`` (C, M, 2) warm from ``previous`` (None: cold) with ``rig`` (None: free views); a
        camera that sees too little (fewer than three markers with free views) sits out: no view, no residuals,
        and with a rig its view still follows from the others'. Never raises for a frame: a frame the solver
        refuses (absurd points) is a failed result saying so."""
        found = np.isfinite(points[..., 0]).sum(axis=1)
        active = np.flatnonzero(found >= (1 if rig is not None else 3))
        if previous is not None and (len(previous.views) != len(self.cameras)
                                     or any(previous.views[c] is None for c in active)):
            previous = None
        try:
            if active.size == len(self.cameras):
                return solve(self.puppet, points, self.cameras, rig=rig, start=previous, options=options)
            if active.size == 0:
                return solve(self.puppet, points, self.cameras, rig=rig, options=options)  # says why
            cams = [self.cameras[c] for c in active]
            sub_rig = None if rig is None else Rig(rig.R_cam_from_rig[active], rig.t_cam_from_rig[active])
            start = None
            if previous is not None:
                start = (previous.pose, tuple(previous.views[c] for c in active))
            sub = solve(self.puppet, points[active], cams, rig=sub_rig, start=start, options=options)
        except ValueError as exc:  # a frame the solver refuses (absurd points): a failed frame, not a crash
            log.warning("solve refused the frame: %s", exc)
            problem = build_problem(self.puppet, np.full_like(points, np.nan), self.cameras)
            return failed_result(problem, f"the solver refused this frame: {exc}", 0, "none")
        # back to all cameras: the ones that sat out have no view and no residuals
        views = [None] * len(self.cameras)
        residuals = np.full(points.shape[:2], np.nan)
        for k, c in enumerate(active):
            views[c] = sub.views[k]
            residuals[c] = sub.residuals_px[k]
        if sub_rig is not None and sub.root_in_rig is not None:
            # a locked rig still knows where the figure stands for the cameras that sat out
            root = sub.root_in_rig
            for c in np.setdiff1d(np.arange(len(self.cameras)), active):
                R_cr, t_cr = rig.R_cam_from_rig[c], rig.t_cam_from_rig[c]
                views[c] = View(R_cr @ root.R_cam_from_root, R_cr @ root.t_cam_from_root + t_cr)
        note = f"camera(s) {[int(c) for c in np.setdiff1d(np.arange(len(self.cameras)), active)]} sat this frame out"
        return replace(sub, views=tuple(views), residuals_px=residuals, message=f"{sub.message}; {note}",
                       hypotheses=())


def better(cold, warm):
    """Whether the cold fit explains the frame better than the warm one: a sane residual first, then more
    markers within INLIER_PX, then a clearly lower RMS. Otherwise the warm fit stays: it carries the previous
    frames' choice where one camera cannot tell (the mirror twins fit equally well)."""
    if not cold:
        return False
    if not warm:
        return True
    nc, nw = int(inliers(cold).sum()), int(inliers(warm).sum())
    if nc != nw:
        return nc > nw
    return cold.rms_px < 0.8 * warm.rms_px
