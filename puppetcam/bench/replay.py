"""``puppetcam bench replay``: end-to-end replay speed, memory and accuracy on a bundled session.

Replays a sample session (decode, detect, solve, key every frame into the timeline) in this process and
compares each solved frame with the session's ground truth (``truth.json``): the mean 3D joint error in the
figure's own pelvis frame, in % of its height. Memory: the peak resident size, and how much the resident
size grew between the end of the first fifth of the frames and the end (flat memory means little growth).
"""

from __future__ import annotations

import resource
import time
from pathlib import Path

import numpy as np

from ..model.kinematics import Skeleton, pose_from_angles
from ..model.puppet import Puppet
from ..pipeline import replay
from ..synth.session import load_truth


def _rss_mb():
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * resource.getpagesize() / 2**20


def run(puppet: Puppet, session, *, keys="every", progress=None):
    session = Path(session)
    truth = load_truth(session / "truth.json")
    skel = Skeleton(puppet)
    errors, rss = [], {}
    frames = int(truth["frames"])

    def on_frame(fit, images, cameras):
        if fit.index == max(1, frames // 5):
            rss["early"] = _rss_mb()
        if fit.failed or fit.index >= frames:
            return
        true_pose = pose_from_angles(puppet, np.asarray(truth["angles_rad"][fit.index], dtype=float))
        d = np.linalg.norm(skel.marker_positions(fit.result.pose.R_local) - skel.marker_positions(true_pose.R_local),
                           axis=1)
        errors.append(100.0 * d.mean() / puppet.height_m)

    replay([session], puppet, keys="every", progress=None, on_frame=None)  # compile and warm caches
    t0 = time.perf_counter()
    report = replay([session], puppet, keys=keys, progress=progress, on_frame=on_frame)
    seconds = time.perf_counter() - t0
    err = np.array(errors)
    return {
        "config": {"session": str(session), "keys": keys, "frames": report.frames, "cameras": len(report.cameras),
                   "size": [report.cameras[0].width, report.cameras[0].height]},
        "frame_sets_per_s": report.frames / seconds,
        "seconds": seconds,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "rss_growth_mb": _rss_mb() - rss.get("early", _rss_mb()),
        "median_error_pct_height": float(np.median(err)) if err.size else None,
        "p95_error_pct_height": float(np.percentile(err, 95)) if err.size else None,
        "failed_frames": report.failed_frames,
        "keys": len(report.timeline),
        "mean_rms_px": report.mean_rms_px,
    }


def format_table(report):
    c = report["config"]
    rows = [
        ("session", f"{c['session']} ({c['frames']} frame-sets, {c['cameras']} cameras, {c['size'][0]}x{c['size'][1]})"),
        ("frame_sets_per_s", f"{report['frame_sets_per_s']:.1f}  (decode + detect + solve + timeline)"),
        ("peak_rss_mb", f"{report['peak_rss_mb']:.0f}"),
        ("rss_growth_mb", f"{report['rss_growth_mb']:.1f}  (from the first fifth of the frames to the end)"),
        ("median_error_pct_height", f"{report['median_error_pct_height']:.3f}"),
        ("p95_error_pct_height", f"{report['p95_error_pct_height']:.3f}"),
        ("failed_frames", f"{report['failed_frames']}"),
        ("keys", f"{report['keys']} ({c['keys']})"),
        ("mean_rms_px", f"{report['mean_rms_px']:.3f}"),
    ]
    return "\n".join(f"{k:<26}{v}" for k, v in rows)
