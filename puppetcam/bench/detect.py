"""``puppetcam bench detect``: speed and accuracy of the marker detector on seeded synthetic renders.

Each frame: a pose within limits (random, blended halfway to rest), a camera 0.55-0.85 m from the figure at
azimuth +-70 deg and elevation -10..35 deg, a cluttered room with three marker-coloured distractor hues (big
boxes, stripes, specks), an animator's hand near a random marker in 70 % of the frames, and a random webcam
(per camera of 10 frames: white balance +-10 % and gain 0.8-1.15; per frame on top: +-3 % white balance,
+-15 % gain, blur 0.4-1 px, noise 0.5-1.5 %, JPEG quality 70-95). Each camera's colours are learned from a
calibration frame first (rest pose, markers at their true positions: what ``puppetcam colours learn`` does
with the user's clicks). The detector gets predicted positions as a tracker would: the true projections plus
2 px Gaussian noise, and searches the box around them grown by 30 px (``roi_margin_px``), as it does when
tracking; the whole-frame times are measured too and shown beside the table (not in the JSON).

A marker counts as *visible* when at least 90 % of it is unhidden, its centre projects inside the image and
its radius is at least 5 px: recall and centroid errors are over those. A report is *at the wrong joint* when
it lies on another marker (within that marker's radius + 1 px, and nearer that marker's centre than its own)
and not within 3 px of its own; a report is a *false positive* when its marker is hidden (under 5 % visible or
outside the image), at the wrong joint, or more than 3 px from its marker's true centre.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cv2
import numpy as np

from ..markers.detector import MarkerDetector
from ..markers.profile import default_profile, hue_of_hex, learn_profile
from ..model.puppet import Puppet
from ..progress import Progress
from ..synth.disturb import Degradation, clutter_background, degrade, random_degradation
from ..synth.motion import key_poses
from ..synth.problems import look_at, pinhole
from ..synth.raster import Raster
from ..synth.render import Hand, render_figure
from ..model.kinematics import Skeleton, pose_from_angles, rest_pose
from ..model.rotations import matrix_from_axis_angle

KEYS = ("ms_per_frame_640x480", "ms_per_frame_1280x720", "median_centroid_error_px", "p95_centroid_error_px",
        "recall", "false_positive_rate", "wrong_joint")
SIZES = ((640, 480, 600.0), (1280, 720, 900.0))


@dataclass(frozen=True)
class DetectBenchConfig:
    frames: int = 60  # per image size
    frames_per_camera: int = 10
    seed: int = 0
    prediction_noise_px: float = 2.0
    hand_fraction: float = 0.7
    repeats: int = 3  # timing: best of this many runs of each frame
    roi_margin_px: float = 30.0  # search only the box around the predictions grown by this much


def _camera_look(rng):
    """A camera's lasting colour response: white balance +-10 %, gain 0.8..1.15."""
    return rng.uniform(0.9, 1.1, 3), rng.uniform(0.8, 1.15)


def _jitter(rng, look):
    """One frame's camera effects: the camera's look shifted by +-3 % white balance and +-15 % gain (auto
    exposure and white balance drifting, the light changing), random blur, noise and JPEG quality."""
    d = random_degradation(rng)
    wb, gain = look
    return Degradation(gain * rng.uniform(0.85, 1.15), tuple(wb * rng.uniform(0.97, 1.03, 3)), d.blur_sigma_px,
                       d.noise_sigma, d.jpeg_quality)


def scenes(puppet: Puppet, config: DetectBenchConfig, width, height, focal_px, rng):
    """Yield (image, truth, camera_index) for ``config.frames`` seeded random scenes of the given size.

    Scenes come in groups of ``config.frames_per_camera`` sharing one camera look; each group starts with a
    calibration frame (camera_index -1: the rest pose facing the camera, no hand), from which the benchmark
    learns the colour profile the way a user does with ``puppetcam colours learn``."""
    camera = pinhole(width, height, focal_px)
    raster = Raster(camera.K, width, height)
    skel = Skeleton(puppet)
    hues = [hue_of_hex(puppet.joints[i].colour_hex) for i in puppet.marker_joints]
    poses = key_poses(puppet, rng, config.frames + 1, scale=0.6)[1:]
    look = None
    for n, angles in enumerate(poses):
        if n % config.frames_per_camera == 0:
            look = _camera_look(rng)
            background = clutter_background(width, height, rng,
                                             distractor_hues_deg=list(rng.choice(hues, 3, replace=False)))
            view = look_at(np.array([0.0, 0.05, 0.7]), np.zeros(3))
            truth = render_figure(raster, puppet, rest_pose(puppet), view, camera, background_rgb=background)
            yield degrade(raster.colour, rng, _jitter(rng, look)), truth, -1
        pose = pose_from_angles(puppet, angles)
        az, el = np.radians(rng.uniform(-70, 70)), np.radians(rng.uniform(-10, 35))
        d = rng.uniform(0.55, 0.85)
        target = rng.normal(0.0, 0.01, 3)
        view = look_at(target + d * np.array([np.cos(el) * np.sin(az), np.sin(el), np.cos(el) * np.cos(az)]), target)
        hand = None
        if rng.random() < config.hand_fraction:
            joint = skel.forward(pose.R_local)[1][puppet.marker_joints[int(rng.integers(len(hues)))]]
            axis = rng.normal(size=3)
            hand = Hand(joint + rng.normal(0.0, 0.04, 3) + np.array([0.0, 0.0, 0.03]),
                        matrix_from_axis_angle(axis / np.linalg.norm(axis), rng.uniform(0, 2 * np.pi)))
        truth = render_figure(raster, puppet, pose, view, camera, hand=hand, background_rgb=background)
        yield degrade(raster.colour, rng, _jitter(rng, look)), truth, n // config.frames_per_camera


def run(puppet: Puppet, config: DetectBenchConfig, *, progress=True):
    cv2.setNumThreads(1)
    rng = np.random.default_rng(config.seed)
    report, extra = {}, {}
    errors, visible_n, found_n, reports, false_pos, wrong = [], 0, 0, 0, 0, 0
    bar = Progress(len(SIZES) * config.frames, "detect", disable=not progress)
    base = default_profile(puppet)
    for width, height, focal in SIZES:
        times, full_times = [], []
        for image, truth, group in scenes(puppet, config, width, height, focal, rng):
            if group < 0:  # calibration frame: learn this camera's colours from the visible markers
                clicks = {name: truth.projections_px[m] for m, name in enumerate(puppet.marker_names)
                          if truth.visible_fraction[m] >= 0.9}
                detector = MarkerDetector(learn_profile(image, clicks, base=base, radius_px=3.0), puppet.marker_names)
                continue
            pred = truth.projections_px + rng.normal(0.0, config.prediction_noise_px, truth.projections_px.shape)
            best, best_full = np.inf, np.inf
            for _ in range(config.repeats):
                t0 = time.perf_counter()
                det = detector.detect(image, predicted_px=pred, roi_margin_px=config.roi_margin_px)
                t1 = time.perf_counter()
                detector.detect(image, predicted_px=pred)
                best = min(best, t1 - t0)
                best_full = min(best_full, time.perf_counter() - t1)
            times.append(best * 1000.0)
            full_times.append(best_full * 1000.0)
            px, gt = det.points_px, truth.projections_px
            err = np.linalg.norm(px - gt, axis=1)
            vis = (truth.visible_fraction >= 0.9) & np.isfinite(gt[:, 0]) & (truth.radius_px >= 5.0)
            rep = np.isfinite(px[:, 0])
            hidden = (truth.visible_fraction < 0.05) | ~np.isfinite(gt[:, 0])
            d_other = np.linalg.norm(px[:, None, :] - gt[None, :, :], axis=2)
            np.fill_diagonal(d_other, np.inf)
            d_other = np.nan_to_num(d_other, nan=np.inf)
            # on another marker, and nearer its centre than its own (a covered marker's centre a few pixels off,
            # over the marker in front of it, is inaccurate, not given to the wrong joint)
            on_other = np.any((d_other <= truth.radius_px[None, :] + 1.0) & (truth.visible_fraction[None, :] > 0)
                              & (d_other < np.nan_to_num(err, nan=np.inf)[:, None]), axis=1)
            wrong_here = rep & on_other & ~(err <= 3.0)
            ok = vis & rep & (err <= 3.0)
            errors.extend(err[ok])
            visible_n += int(vis.sum())
            found_n += int(ok.sum())
            reports += int(rep.sum())
            false_pos += int((rep & (hidden | wrong_here | ~(np.nan_to_num(err, nan=np.inf) <= 3.0))).sum())
            wrong += int(wrong_here.sum())
            bar.update()
        report[f"ms_per_frame_{width}x{height}"] = float(np.median(times))
        extra[f"ms_per_frame_{width}x{height}_whole_frame"] = float(np.median(full_times))
    bar.close()
    errors = np.array(errors)
    report["median_centroid_error_px"] = float(np.median(errors)) if errors.size else float("nan")
    report["p95_centroid_error_px"] = float(np.percentile(errors, 95)) if errors.size else float("nan")
    report["recall"] = found_n / visible_n if visible_n else float("nan")
    report["false_positive_rate"] = false_pos / reports if reports else 0.0
    report["wrong_joint"] = int(wrong)
    return {k: report[k] for k in KEYS}, extra


TARGETS = {"ms_per_frame_640x480": "<= 2.5", "ms_per_frame_1280x720": "<= 8", "median_centroid_error_px": "<= 0.3",
           "p95_centroid_error_px": "<= 1", "recall": ">= 0.99", "false_positive_rate": "", "wrong_joint": "= 0"}


def format_table(report, extra=None):
    """Markdown table of the report; ``extra`` rows (the whole-frame times) are shown after it."""
    lines = ["| measure | value | target |", "| --- | --- | --- |"]
    for k in KEYS:
        v = report[k]
        text = f"{v:d}" if isinstance(v, int) else f"{v:.4f}" if k in ("recall", "false_positive_rate") else f"{v:.3f}"
        lines.append(f"| {k} | {text} | {TARGETS[k]} |")
    for k, v in (extra or {}).items():
        lines.append(f"| {k} (no region of interest) | {v:.3f} | |")
    return "\n".join(lines)
