"""``puppetcam bench robust``: the whole tracking pipeline on stress scenarios it was not tuned on.

Each scenario of :mod:`puppetcam.synth.scenarios` is rendered with its own seed (``--frames`` frame-sets, 60 by
default) and run through a :class:`~puppetcam.pipeline.Tracker` as replay runs it: calibrated intrinsics, the
camera rig unknown (the tracker estimates and locks it), and each camera's colours learned from its first
frame the way ``puppetcam colours learn`` does with a user's clicks (clicks on the markers at least 90 %
visible there). What is measured, per scenario and pooled over the scenarios with two or more cameras:

- ``recall``: of the markers visible in a camera (at least half of the marker unhidden, its centre in the
  image), the share the tracker reported within ``max(3 px, 0.35 radius)`` of the true projection;
- ``wrong_joint``: reports lying on another marker (within its radius + 1 px, nearer its centre than their
  own) and farther than the tolerance from their own;
- ``false_positive_rate``: of all reports, those whose marker is hidden (under 5 % visible or outside the
  image), at a wrong joint, or farther than the tolerance from their marker;
- ``centroid_median_px`` / ``centroid_p95_px``: error of the found markers of radius >= 5 px;
- ``frames_solved``: share of frame-sets with a pose; ``median_error_pct_height`` / ``p95_...`` /
  ``max_...`` / ``frames_over_2pct``: mean 3D error of the markers in the figure's own (pelvis) frame, in % of its
  height, over the solved frame-sets;
- ``frames_recovered``: frame-sets where the tracker searched the whole images again and the cold fit won;
- ``frame_sets_per_s``: the tracker's own speed on the scenario (detection and solving, not rendering);
- ``detector_recall`` / ``detector_wrong_joint``: the detector alone on whole frames with no predictions.

One-camera scenarios are reported apart: their detection figures count, but their pose error is the
one-webcam problem (mirror-image limbs), not tracking.
"""

from __future__ import annotations

import time

import numpy as np

from ..markers.detector import MarkerDetector
from ..markers.profile import default_profile, learn_profile
from ..model.kinematics import Skeleton
from ..model.puppet import Puppet
from ..pipeline.tracker import Tracker
from ..progress import Progress
from ..synth.scenarios import SCENARIOS, render_scenario

COLUMNS = ("recall", "wrong_joint", "false_positive_rate", "centroid_median_px", "centroid_p95_px",
           "frames_solved", "median_error_pct_height", "p95_error_pct_height", "max_error_pct_height",
           "frames_over_2pct", "frames_recovered", "frame_sets_per_s", "detector_recall", "detector_wrong_joint")
SEED0 = 1000  # scenario k uses seed SEED0 + k * 7919 + seed


class _Tally:
    """Counts and samples of one scenario."""

    def __init__(self):
        self.visible = self.found = self.reports = self.false_pos = self.wrong = 0
        self.det_visible = self.det_found = self.det_wrong = 0
        self.centroid = []
        self.errors = []
        self.frames = self.solved = self.recovered = 0
        self.seconds = 0.0

    def add_detection(self, points, truth, *, tracker=True):
        gt, r = truth.projections_px, truth.radius_px
        tol = np.maximum(3.0, 0.35 * r)
        err = np.linalg.norm(points - gt, axis=1)
        rep = np.isfinite(points[:, 0])
        vis = truth.visible & np.isfinite(gt[:, 0])
        ok = rep & vis & (np.nan_to_num(err, nan=np.inf) <= tol)
        d_other = np.linalg.norm(points[:, None, :] - gt[None, :, :], axis=2)
        np.fill_diagonal(d_other, np.inf)
        d_other = np.nan_to_num(d_other, nan=np.inf)
        # on another marker, and nearer its centre than its own
        on_other = np.any((d_other <= r[None, :] + 1.0) & (truth.visible_fraction[None, :] > 0)
                          & (d_other < np.nan_to_num(err, nan=np.inf)[:, None]), axis=1)
        wrong = rep & on_other & ~(np.nan_to_num(err, nan=np.inf) <= tol)
        if not tracker:
            self.det_visible += int(vis.sum())
            self.det_found += int(ok.sum())
            self.det_wrong += int(wrong.sum())
            return
        hidden = (truth.visible_fraction < 0.05) | ~np.isfinite(gt[:, 0])
        self.visible += int(vis.sum())
        self.found += int(ok.sum())
        self.reports += int(rep.sum())
        self.wrong += int(wrong.sum())
        self.false_pos += int((rep & (hidden | wrong | ~(np.nan_to_num(err, nan=np.inf) <= tol))).sum())
        self.centroid.extend(err[ok & (r >= 5.0)])

    def summary(self):
        e = np.array(self.errors)
        c = np.array(self.centroid)

        def pct(a, q):
            return float(np.percentile(a, q)) if a.size else float("nan")

        return {
            "frames": self.frames,
            "recall": self.found / self.visible if self.visible else float("nan"),
            "wrong_joint": int(self.wrong),
            "false_positive_rate": self.false_pos / self.reports if self.reports else 0.0,
            "centroid_median_px": pct(c, 50), "centroid_p95_px": pct(c, 95),
            "frames_solved": self.solved / self.frames if self.frames else float("nan"),
            "median_error_pct_height": pct(e, 50), "p95_error_pct_height": pct(e, 95),
            "max_error_pct_height": float(e.max()) if e.size else float("nan"),
            "frames_over_2pct": int((e > 2.0).sum()),
            "frames_recovered": int(self.recovered),
            "frame_sets_per_s": self.frames / self.seconds if self.seconds > 0 else float("nan"),
            "detector_recall": self.det_found / self.det_visible if self.det_visible else float("nan"),
            "detector_wrong_joint": int(self.det_wrong),
        }

    def merge(self, other):
        for k in ("visible", "found", "reports", "false_pos", "wrong", "det_visible", "det_found", "det_wrong",
                  "frames", "solved", "recovered", "seconds"):
            setattr(self, k, getattr(self, k) + getattr(other, k))
        self.centroid += other.centroid
        self.errors += other.errors


def learned_detectors(puppet: Puppet, frame, *, min_visible=0.9):
    """One detector per camera with colours learned from ``frame`` (a ScenarioFrame) at the clearly visible
    markers' true positions, as a user clicks them for ``puppetcam colours learn``."""
    base = default_profile(puppet)
    detectors = []
    for image, truth in zip(frame.images, frame.truths):
        clicks = {name: truth.projections_px[m] for m, name in enumerate(puppet.marker_names)
                  if truth.visible_fraction[m] >= min_visible and np.isfinite(truth.projections_px[m, 0])}
        radius = float(np.clip(np.nanmedian(truth.radius_px) * 0.6, 1.5, 5.0))
        profile = learn_profile(image, clicks, base=base, radius_px=radius) if clicks else base
        detectors.append(MarkerDetector(profile, puppet.marker_names))
    return detectors


def run_scenario(puppet: Puppet, scenario, frames, *, seed=0, tracker_options=None, on_step=None):
    """Run one scenario through the tracker; returns its :class:`_Tally`."""
    cameras, stream = render_scenario(puppet, scenario, frames, seed=seed)
    skel = Skeleton(puppet)
    tally = _Tally()
    tracker = None
    whole = None
    for frame in stream:
        if tracker is None:
            detectors = learned_detectors(puppet, frame)
            tracker = Tracker(puppet, [c.intrinsics for c in cameras], detectors, **(tracker_options or {}))
            whole = detectors
        t0 = time.perf_counter()
        fit = tracker.step(list(frame.images), index=frame.index, time_s=frame.time_s)
        tally.seconds += time.perf_counter() - t0
        tally.frames += 1
        tally.recovered += int(fit.recovered)
        for c, truth in enumerate(frame.truths):
            tally.add_detection(fit.points_px[c], truth)
            tally.add_detection(whole[c].detect(frame.images[c]).points_px, truth, tracker=False)
        if not fit.failed:
            tally.solved += 1
            d = np.linalg.norm(skel.marker_positions(fit.result.pose.R_local)
                               - skel.marker_positions(frame.pose.R_local), axis=1)
            tally.errors.append(100.0 * d.mean() / puppet.height_m)
        if on_step is not None:
            on_step()
    return tally


def run(puppet: Puppet, *, frames=60, seed=0, scenarios=None, progress=True):
    names = list(scenarios or SCENARIOS)
    unknown = [n for n in names if n not in SCENARIOS]
    if unknown:
        raise ValueError(f"unknown scenario(s) {', '.join(unknown)}; scenarios are {', '.join(SCENARIOS)}")
    bar = Progress(frames * len(names), "robust", disable=not progress)
    per, pooled, single = {}, _Tally(), _Tally()
    for k, name in enumerate(names):
        sc = SCENARIOS[name]
        tally = run_scenario(puppet, sc, frames, seed=SEED0 + list(SCENARIOS).index(name) * 7919 + seed,
                             on_step=bar.update)
        per[name] = {"summary": sc.summary, "cameras": sc.cameras, **tally.summary()}
        (pooled if sc.cameras >= 2 else single).merge(tally)
    bar.close()
    return {"config": {"frames": frames, "seed": seed, "scenarios": names},
            "scenarios": per, "overall": pooled.summary(), "one_camera": single.summary()}


TARGETS = {"recall": ">= 0.99", "wrong_joint": "0", "centroid_median_px": "<= 0.5", "centroid_p95_px": "<= 1.5",
           "frames_solved": ">= 0.995", "median_error_pct_height": "<= 0.5", "p95_error_pct_height": "<= 1.5",
           "max_error_pct_height": "<= 5"}
_SHORT = {"recall": "recall", "wrong_joint": "wrong", "false_positive_rate": "fp", "centroid_median_px": "c_med",
          "centroid_p95_px": "c_p95", "frames_solved": "solved", "median_error_pct_height": "err_med",
          "p95_error_pct_height": "err_p95", "max_error_pct_height": "err_max", "frames_over_2pct": ">2%", "frames_recovered": "recov",
          "frame_sets_per_s": "sets/s", "detector_recall": "det_rec", "detector_wrong_joint": "det_wr"}


def _cell(key, v):
    if v is None or (isinstance(v, float) and v != v):
        return "-"
    if isinstance(v, int):
        return str(v)
    if key in ("recall", "frames_solved", "detector_recall"):
        return f"{100 * v:.2f}%"
    if key == "false_positive_rate":
        return f"{100 * v:.2f}%"
    if key == "frame_sets_per_s":
        return f"{v:.0f}"
    return f"{v:.3f}"


def format_table(report):
    head = f"{'scenario':<15}" + "".join(f"{_SHORT[k]:>9}" for k in COLUMNS)
    lines = [head, "-" * len(head)]
    rows = [(n, r) for n, r in report["scenarios"].items() if r["cameras"] >= 2]
    rows += [("ALL >=2 cams", report["overall"])]
    rows += [(f"{n} (apart)", r) for n, r in report["scenarios"].items() if r["cameras"] < 2]
    for name, r in rows:
        lines.append(f"{name:<15}" + "".join(f"{_cell(k, r.get(k)):>9}" for k in COLUMNS))
    lines.append("targets: " + ", ".join(f"{_SHORT[k]} {v}" for k, v in TARGETS.items())
                 + " (two or more cameras; one camera: detection only)")
    return "\n".join(lines)
