"""Pictures of a fit: measured markers drawn solid, the fitted model's projection as a wireframe over them.

The look of the paper's Figure 1: each bone a line between projected joint centres, each measured marker a
filled disc in its colour, each fitted joint a ring coloured by its residual (green under 1 px, yellow under
3 px, red beyond). Works on any BGR uint8 image, a camera frame or a blank canvas.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..model.camera import Intrinsics
from ..model.kinematics import Skeleton
from ..model.puppet import Puppet

_WIRE = (255, 255, 255)


def _bgr(hex_colour):
    h = hex_colour.lstrip("#")
    return int(h[4:6], 16), int(h[2:4], 16), int(h[0:2], 16)


def residual_colour(px):
    """BGR colour of a residual in pixels: green, yellow or red; grey when unknown."""
    if not np.isfinite(px):
        return (128, 128, 128)
    return (0, 200, 0) if px < 1.0 else (0, 220, 255) if px < 3.0 else (0, 0, 255)


def draw_fit(image, puppet: Puppet, camera: Intrinsics, view, pose, *, measured_px=None, residuals_px=None,
             label=None, scale=1):
    """Draw the fitted model (and the measured markers) of one camera onto a copy of ``image``.

    image : (H, W, 3) uint8 BGR; view : the camera's View; pose : the fitted Pose
    measured_px : (M, 2) measured marker pixels, NaN where missing; residuals_px : (M,) per-marker residuals
    scale : drawing supersampling for smooth lines (1 = none)
    Returns the annotated image (same size).
    """
    img = np.ascontiguousarray(image, dtype=np.uint8).copy()
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"image must be (H, W, 3) uint8 BGR, got shape {img.shape}")
    sk = Skeleton(puppet)
    R_world, origin = sk.forward(pose.R_local)
    X = origin @ view.R_cam_from_root.T + view.t_cam_from_root
    joints_px = camera.project(X)
    # the model's markers where they sit (off the joint centres for a version 2 puppet with offsets)
    markers_px = camera.project(sk.markers_from_frames(R_world, origin) @ view.R_cam_from_root.T
                                + view.t_cam_from_root)
    shift = 4  # fixed-point bits for sub-pixel drawing
    f = float(1 << shift)

    def pt(p):
        return int(round(p[0] * f)), int(round(p[1] * f))

    r = max(3, round(min(img.shape[:2]) / 90))
    for i, j in enumerate(puppet.joints):
        if j.parent >= 0 and np.all(np.isfinite(joints_px[[i, j.parent]])):
            cv2.line(img, pt(joints_px[j.parent]), pt(joints_px[i]), _WIRE, max(1, r // 3), cv2.LINE_AA, shift)
    if measured_px is not None:
        for m, i in enumerate(puppet.marker_joints):
            if np.all(np.isfinite(measured_px[m])):
                cv2.circle(img, pt(measured_px[m]), int(r * f), _bgr(puppet.joints[i].colour_hex), -1,
                           cv2.LINE_AA, shift)
                cv2.circle(img, pt(measured_px[m]), int(r * f), (40, 40, 40), 1, cv2.LINE_AA, shift)
    for m, i in enumerate(puppet.marker_joints):
        if np.all(np.isfinite(markers_px[m])):
            res = np.nan if residuals_px is None else residuals_px[m]
            cv2.circle(img, pt(markers_px[m]), int((r + 3) * f), residual_colour(res), max(1, r // 3), cv2.LINE_AA,
                       shift)
    if label:
        cv2.putText(img, label, (10, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1, cv2.LINE_AA)
    return img


class OverlayVideo:
    """Per-camera overlay videos of a replay (MJPG .avi), and the best-fitting frame-set kept as pictures.

    Feed it each frame-set's fit and images (``add``); ``close`` finishes the videos. ``snapshot`` holds the
    overlays of the frame-set with the most markers found and, among those, the lowest RMS: one image per
    camera, so memory stays flat.
    """

    def __init__(self, folder, puppet: Puppet, camera_ids, *, fps=30.0):
        self.folder = Path(folder)
        self.puppet = puppet
        self.camera_ids = list(camera_ids)
        self.fps = float(fps)
        self._writers = {}
        self.paths = [self.folder / f"overlay_{cid}.avi" for cid in self.camera_ids]
        self.snapshot = None
        self._snapshot_score = None

    def add(self, fit, images, cameras):
        """Draw one frame-set: its FrameFit, the images (None for a missing frame) and the cameras' Intrinsics."""
        drawn = []
        for c, (image, cam) in enumerate(zip(images, cameras)):
            if image is None:
                drawn.append(None)
                continue
            r = fit.result
            if fit.failed or r is None or r.pose is None:
                img = np.ascontiguousarray(image).copy()
                for m, i in enumerate(self.puppet.marker_joints):
                    if np.all(np.isfinite(fit.points_px[c, m])):
                        x, y = (int(round(v)) for v in fit.points_px[c, m])
                        cv2.circle(img, (x, y), 5, _bgr(self.puppet.joints[i].colour_hex), -1, cv2.LINE_AA)
                cv2.putText(img, f"frame {fit.index}: no fit ({fit.reason[:60]})", (10, 24),
                            cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 255), 1, cv2.LINE_AA)
            else:
                rms = float(np.sqrt(np.nanmean(r.residuals_px[c] ** 2))) if np.isfinite(r.residuals_px[c]).any() \
                    else float("nan")
                img = draw_fit(image, self.puppet, cam, r.views[c], r.pose, measured_px=fit.points_px[c],
                               residuals_px=r.residuals_px[c],
                               label=f"{self.camera_ids[c]}  frame {fit.index}  RMS {rms:.2f} px")
            self._write(c, img)
            drawn.append(img)
        if not fit.failed:
            score = (int(np.isfinite(fit.points_px[..., 0]).sum()), -fit.rms_px)
            if self._snapshot_score is None or score > self._snapshot_score:
                self._snapshot_score, self.snapshot = score, drawn

    def _write(self, c, img):
        writer = self._writers.get(c)
        if writer is None:
            self.folder.mkdir(parents=True, exist_ok=True)
            h, w = img.shape[:2]
            writer = cv2.VideoWriter(str(self.paths[c]), cv2.VideoWriter_fourcc(*"MJPG"), self.fps, (w, h))
            if not writer.isOpened():
                raise OSError(f"{self.paths[c]}: cannot write an MJPG video here")
            self._writers[c] = writer
        writer.write(img)

    def close(self):
        for writer in self._writers.values():
            writer.release()
        self._writers = {}
