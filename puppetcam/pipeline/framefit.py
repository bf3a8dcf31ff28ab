"""The outcome of one frame-set and what a fit predicts of the next: where each marker falls in each camera and
how far away, and which markers a fit explains."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.puppet import Puppet
from ..solve import SolveResult, skeleton

INLIER_PX = 3.0  # a marker the fit explains lies this close to where the pose puts it


@dataclass(frozen=True)
class FrameFit:
    """The outcome of one frame-set.

    index : frame-set number; time_s : its time; points_px : (C, M, 2) detected markers, NaN where not found;
    result : the SolveResult (None when nothing could be solved); failed : True when there is no usable pose;
    reason : why it failed, empty otherwise; locked : solved with the rig locked; recovered : the whole images
    were searched again and solved cold this frame (after a jump or a lost fit); notes : per-camera problems
    with this frame-set's images (a camera that sat it out because its image was missing, of the wrong size or
    not an image), as "cam N: ..." strings; coverage : (C, M) the share of each found marker's rim its detection
    saw (:attr:`puppetcam.markers.Detection.coverage`: under 1 for a marker partly covered), NaN where
    ``points_px`` is; None where not known.
    """

    index: int
    time_s: float
    points_px: np.ndarray
    result: SolveResult | None
    failed: bool
    reason: str = ""
    locked: bool = False
    recovered: bool = False
    notes: tuple = ()
    coverage: np.ndarray | None = None

    @property
    def rms_px(self):
        return float("nan") if self.result is None else self.result.rms_px


def predict_px(puppet: Puppet, result: SolveResult, cameras):
    """Where the markers of ``result`` fall in each camera: (C, M, 2) pixels, NaN behind a camera."""
    return predict_markers(puppet, result, cameras)[0]


def predict_markers(puppet: Puppet, result: SolveResult, cameras):
    """(pixels (C, M, 2), depth (C, M) metres) of the markers of ``result`` in each camera; NaN behind a camera
    or for a camera without a view."""
    P = skeleton(puppet).marker_positions(result.pose.R_local)
    px, depth = [], []
    for view, cam in zip(result.views, cameras):
        if view is None:
            px.append(np.full((len(P), 2), np.nan))
            depth.append(np.full(len(P), np.nan))
            continue
        X = P @ view.R_cam_from_root.T + view.t_cam_from_root
        px.append(cam.project(X))
        depth.append(np.where(X[:, 2] > 1e-9, X[:, 2], np.nan))
    return np.stack(px), np.stack(depth)


def inliers(result: SolveResult, *, limit_px=INLIER_PX):
    """(C, M) bool: the observed markers the fit explains (residual within ``limit_px``)."""
    if result is None or result.pose is None:
        return np.zeros((0, 0), dtype=bool)
    r = result.residuals_px
    return np.isfinite(r) & (r <= limit_px)
