"""Frames to poses, one frame-set at a time: detect each camera's markers, solve, remember for the next frame.

The tracker is the streaming heart of replay and of the app's live view. Each step:

1. predicts every marker's pixel position from the previous solve (its pose through its views), so the
   detector can pick the right blob and search only around the prediction;
2. detects the markers in each camera's image;
3. solves warm from the previous frame, or cold on the first frame and whenever the fit was lost;
4. once enough frames have been solved with free views, estimates the cameras' relative poses from them and
   from then on solves with the rig locked (6 unknowns a frame instead of 6 per camera).

It keeps only the previous result, so memory stays flat however long the recording is.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np

from ..markers.detector import MarkerDetector
from ..model.camera import Intrinsics
from ..model.kinematics import Skeleton
from ..model.puppet import Puppet
from ..model.views import Rig, View
from ..solve import SolveResult, SolverOptions, rig_from_solves, solve

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FrameFit:
    """The outcome of one frame-set.

    index : frame-set number; time_s : its time; points_px : (C, M, 2) detected markers, NaN where not found;
    result : the SolveResult (None when nothing could be solved); failed : True when there is no usable pose;
    reason : why it failed, empty otherwise; locked : solved with the rig locked.
    """

    index: int
    time_s: float
    points_px: np.ndarray
    result: SolveResult | None
    failed: bool
    reason: str = ""
    locked: bool = False

    @property
    def rms_px(self):
        return float("nan") if self.result is None else self.result.rms_px


def predict_px(puppet: Puppet, result: SolveResult, cameras):
    """Where the markers of ``result`` fall in each camera: (C, M, 2) pixels, NaN behind a camera."""
    P = Skeleton(puppet).marker_positions(result.pose.R_local)
    out = []
    for view, cam in zip(result.views, cameras):
        if view is None:
            out.append(np.full((len(P), 2), np.nan))
            continue
        out.append(cam.project(P @ view.R_cam_from_root.T + view.t_cam_from_root))
    return np.stack(out)


class Tracker:
    """Streaming detection and solving for a fixed set of cameras.

    cameras : C Intrinsics, in the order images are passed to :meth:`step`
    detector : a MarkerDetector for the puppet's markers, shared by all cameras, or a sequence of C of them (one
        per camera: cameras see hues differently, so each can have its own learned colours)
    rig : a known rig to lock from the start (None: free views)
    lock_rig_after : after this many good free-view solves, estimate the rig and lock it (None: never)
    roi_margin_px : search only this far around predicted markers (None: the whole image)
    """

    def __init__(self, puppet: Puppet, cameras, detector: MarkerDetector, *, options: SolverOptions | None = None,
                 rig: Rig | None = None, lock_rig_after: int | None = 15, roi_margin_px: float | None = 40.0):
        self.puppet = puppet
        self.cameras = list(cameras)
        if not self.cameras or not all(isinstance(c, Intrinsics) for c in self.cameras):
            raise ValueError("cameras must be a non-empty list of Intrinsics")
        detectors = (detector,) * len(self.cameras) if isinstance(detector, MarkerDetector) else tuple(detector)
        if len(detectors) != len(self.cameras):
            raise ValueError(f"got {len(detectors)} detectors for {len(self.cameras)} cameras: give one for all "
                             "cameras or one per camera")
        for c, d in enumerate(detectors):
            if not isinstance(d, MarkerDetector):
                raise ValueError(f"detector {c} must be a MarkerDetector, got {type(d).__name__}")
            if tuple(d.marker_names) != tuple(puppet.marker_names):
                raise ValueError(f"detector {c}'s markers are not the puppet's")
        if rig is not None and rig.n_cameras != len(self.cameras):
            raise ValueError(f"the rig has {rig.n_cameras} cameras, the tracker {len(self.cameras)}")
        if lock_rig_after is not None and lock_rig_after < 1:
            raise ValueError(f"lock_rig_after must be positive or None, got {lock_rig_after}")
        self.detectors = detectors
        self.options = options or SolverOptions()
        self.rig = rig
        self.lock_rig_after = lock_rig_after
        self.roi_margin_px = roi_margin_px
        self._previous = None
        self._free_solves = []  # good free-view results kept until the rig is estimated

    @property
    def rig_locked(self):
        return self.rig is not None

    def set_detector(self, camera, detector: MarkerDetector):
        """Detect camera ``camera``'s markers with ``detector`` from the next frame on (a new colour profile)."""
        if not isinstance(detector, MarkerDetector) or tuple(detector.marker_names) != tuple(self.puppet.marker_names):
            raise ValueError("detector must be a MarkerDetector for the tracker's puppet")
        detectors = list(self.detectors)
        detectors[camera] = detector
        self.detectors = tuple(detectors)

    def reset(self):
        """Forget the previous pose: the next frame is solved cold."""
        self._previous = None

    def detect(self, images):
        """(C, M, 2) marker pixels in each camera's image (None for a camera without a frame)."""
        if len(images) != len(self.cameras):
            raise ValueError(f"got {len(images)} images for {len(self.cameras)} cameras")
        predicted = None if self._previous is None else predict_px(self.puppet, self._previous, self.cameras)
        M = len(self.puppet.marker_joints)
        points = np.full((len(images), M, 2), np.nan)
        for c, image in enumerate(images):
            if image is None:
                continue
            det = self.detectors[c].detect(image, predicted_px=None if predicted is None else predicted[c],
                                       roi_margin_px=None if predicted is None else self.roi_margin_px)
            points[c] = det.points_px
        return points

    def step(self, images, *, index=0, time_s=0.0) -> FrameFit:
        """Detect and solve one frame-set; never raises for a bad frame (the FrameFit says what went wrong).

        A camera without a frame, or (with free views) with fewer than three markers found, sits this frame
        out: the others are solved and its view in the result is None.
        """
        points = self.detect(images)
        if not np.isfinite(points).any():
            self._previous = None
            return FrameFit(index, time_s, points, None, True, "no marker found in any camera", self.rig_locked)
        result = self._solve(points, self._previous)
        if not result and self._previous is not None and self.roi_margin_px is not None:
            # the prediction may have led the detector astray: look at the whole images, solve cold
            self._previous = None
            points = self.detect(images)
            result = self._solve(points, None)
        if not result:
            self._previous = None
            return FrameFit(index, time_s, points, result, True, result.message, self.rig_locked)
        self._previous = result if all(v is not None for v in result.views) else None
        self._maybe_lock(result)
        return FrameFit(index, time_s, points, result, False, "", self.rig_locked)

    def _solve(self, points, previous):
        found = np.isfinite(points[..., 0]).sum(axis=1)
        active = np.flatnonzero(found >= (1 if self.rig is not None else 3))
        if active.size == len(self.cameras):
            return solve(self.puppet, points, self.cameras, rig=self.rig, start=previous, options=self.options)
        if active.size == 0:
            return solve(self.puppet, points, self.cameras, rig=self.rig, options=self.options)  # says why
        cams = [self.cameras[c] for c in active]
        rig = None if self.rig is None else Rig(self.rig.R_cam_from_rig[active], self.rig.t_cam_from_rig[active])
        start = None
        if previous is not None:
            start = (previous.pose, tuple(previous.views[c] for c in active))
        sub = solve(self.puppet, points[active], cams, rig=rig, start=start, options=self.options)
        # back to all cameras: the ones that sat out have no view and no residuals
        views = [None] * len(self.cameras)
        residuals = np.full(points.shape[:2], np.nan)
        for k, c in enumerate(active):
            views[c] = sub.views[k]
            residuals[c] = sub.residuals_px[k]
        if rig is not None and sub.root_in_rig is not None:
            # a locked rig still knows where the figure stands for the cameras that sat out
            root = sub.root_in_rig
            for c in np.setdiff1d(np.arange(len(self.cameras)), active):
                R_cr, t_cr = self.rig.R_cam_from_rig[c], self.rig.t_cam_from_rig[c]
                views[c] = View(R_cr @ root.R_cam_from_root, R_cr @ root.t_cam_from_root + t_cr)
        note = f"camera(s) {[int(c) for c in np.setdiff1d(np.arange(len(self.cameras)), active)]} sat this frame out"
        return replace(sub, views=tuple(views), residuals_px=residuals, message=f"{sub.message}; {note}",
                       hypotheses=())

    def _maybe_lock(self, result):
        if self.rig is not None or self.lock_rig_after is None or len(self.cameras) < 2:
            return
        if result.ambiguous_markers or any(v is None for v in result.views):
            return
        self._free_solves.append(result)
        if len(self._free_solves) >= self.lock_rig_after:
            self.rig = rig_from_solves(self._free_solves)
            self._free_solves = []
            log.info("camera rig estimated from %d frames; solving with it locked from now on", self.lock_rig_after)
