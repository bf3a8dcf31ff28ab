"""``puppetcam bench selfcal``: measuring the puppet and the cameras from the puppet itself (issue 14, part 5).

Per row (2 cameras with one shot per pose, or 1 camera with 3 shots per pose, the figure turned between them; 10,
20 or 30 frame-sets), ``puppets`` seeded synthetic sessions (:func:`puppetcam.synth.selfcal.selfcal_session`:
random puppet, bones +-20 %, markers about a limb radius off-centre, 50-85 degree cameras, 0.5 px noise; with
``rendered``, the same sessions drawn as images and detected, so hidden markers are missing and the points carry
the detector's errors: :func:`puppetcam.synth.selfcal.rendered_session`, or with ``renderer="blender"`` drawn
by Blender's path tracer, a renderer the detector was not developed beside:
:func:`puppetcam.synth.blender_session.blender_rendered_session`) are calibrated from the bundled mannequin and
the 60 degree guess, with the true height as the scale. Reported:

* bone length error, % of the true height (median and max over every bone of every puppet), and marker offset
  error in mm at 30 cm scale, both in the measurement's convention (:mod:`puppetcam.selfcal.compare`);
* focal length error (% , max over cameras), the rig's rotation error (degrees), the time of the calibration;
* whether the reported uncertainties are honest: each bone's, marker offset component's and focal length's error
  over the standard deviation the calibration reported for it (``z``), as the root mean square over the row and
  the share beyond 3. About 1 and near 0 mean the errors are what the poses and the noise allow (the fit is at the
  limit of what those images tell), so a larger error asks for more telling poses, not a better solver;
* the replay: 30 held-out poses of the same puppet, each frame solved (the pose solver, then refined with the
  puppet's marker offsets: :func:`puppetcam.selfcal.refine.refine_poses`) with the measured puppet and cameras
  (locked rig), with the true ones, with the true puppet and the measured cameras (what the cameras' errors
  alone cost), and with the template and the 60 degree guess (the rig taken from free-view
  solves, as a replay does): the mean 3D error of the turning joints' centres and of the markers in the
  figure's own pelvis frame (as ``bench replay``), % of the height (the end joints' centres are left out: where a wrist's centre lies behind its marker is
  a convention, not a measurement).

The code was developed on seeds 1-6, and seeds 1000-1004 were looked at once before the stuck-frame-set
threshold changed: the default seeds start at 2000.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..model.camera import default_intrinsics
from ..model.kinematics import Skeleton
from ..model.puppet import Puppet
from ..model.rotations import compact_axis_angle_from_matrix
from ..selfcal import SelfcalError, SelfcalOptions, calibrate_puppet
from ..selfcal.compare import canonical_geometry
from ..selfcal.layout import make_layout
from ..synth.selfcal import held_poses, rendered_session, selfcal_session

ROWS = ((2, 1, 10), (2, 1, 20), (2, 1, 30), (1, 3, 10), (1, 3, 20), (1, 3, 30))
RENDERERS = ("drawn", "blender")
REPLAY_FRAMES = 30


@dataclass(frozen=True)
class SelfcalBenchConfig:
    puppets: int = 5
    seed: int = 2000  # developed on seeds 1-6; 1000-1004 were looked at once before the outlier threshold changed
    noise_px: float = 0.5
    replay: bool = True
    rendered: bool = False  # the frame-sets drawn as images and detected instead of Gaussian noise on every marker
    renderer: str = "drawn"  # with rendered: "drawn" (our rasteriser) or "blender" (Cycles, in a bpy subprocess)

    def __post_init__(self):
        if self.renderer not in RENDERERS:
            raise ValueError(f"renderer must be one of {', '.join(RENDERERS)}, got {self.renderer!r}")


def _points(puppet, R_local):
    """The turning joints' centres and every marker in the figure's own root (pelvis) frame, as ``bench replay``
    measures: (K, 3)."""
    skel = Skeleton(puppet)
    R_world, origin = skel.forward(R_local)
    moving = [i for i, j in enumerate(puppet.joints) if j.dof != "fixed"]
    return np.concatenate([origin[moving], skel.marker_positions(R_local)])


def _replay_error(truth, session, puppet, cameras, rig, rng, poses):
    """Mean marker error (% of the true height) over held-out poses projected by the truth, each frame solved
    with ``puppet`` and ``cameras`` (and ``rig``: (R, t) or None) by :func:`puppetcam.selfcal.refine.refine_poses`."""
    from ..model.kinematics import pose_from_angles
    from ..selfcal.refine import refine_poses

    held = selfcal_session(truth, rng, truth=truth, poses=poses, cameras=len(session.cameras), shots=1,
                           noise_px=0.5, like=session)
    R_rig, t_rig = rig if rig is not None else (None, None)
    solved = refine_poses(puppet, [p[0] for p in held.points], cameras, R_rig=R_rig, t_rig=t_rig)
    errs = []
    for got, a in zip(solved, held.angles):
        if got is None:
            errs.append(np.nan)
            continue
        P = _points(puppet, got[0])
        T = _points(truth, pose_from_angles(truth, a).R_local)
        errs.append(float(np.mean(np.linalg.norm(P - T, axis=1))) / truth.height_m * 100)
    errs = np.array(errs)
    return float(np.nanmean(errs)) if np.isfinite(errs).any() else math.nan, int(np.isnan(errs).sum())


def run_one(base: Puppet, seed, cameras, shots, frame_sets, *, noise_px=0.5, replay=True, rendered=False,
            weigh=True, renderer="drawn"):
    rng = np.random.default_rng(seed)
    s = selfcal_session(base, rng, frame_sets=frame_sets, cameras=cameras, shots=shots, noise_px=noise_px)
    if rendered:  # the same session, its points detected in drawn images (hidden markers missing)
        if renderer == "blender":
            from ..synth.blender_session import blender_rendered_session as draw
        else:
            draw = rendered_session
        s = draw(s, np.random.default_rng([seed, 9]))
    truth = s.truth
    guess = [default_intrinsics(c.width, c.height) for c in s.cameras]
    t0 = time.perf_counter()
    try:
        res = calibrate_puppet(base, s.points, guess, options=SelfcalOptions(height_m=truth.height_m),
                               coverage=s.coverage if weigh else None)
    except SelfcalError as exc:
        return {"seed": seed, "failed": str(exc)}
    seconds = time.perf_counter() - t0
    H = truth.height_m
    layout = make_layout(base, cameras)
    L_true, m_true = canonical_geometry(layout, np.linalg.norm(truth.bone_offsets_m, axis=1),
                                        np.array([j.marker_offset_m for j in truth.joints]))
    bones = [j for j in range(1, len(base.joints)) if layout.bone_of_joint[j] >= 0]
    bone_err = np.abs(res.bone_length_m[bones] - L_true[bones]) / H * 100
    mj = list(base.marker_joints)
    marker_err = np.linalg.norm(res.marker_offset_m[mj] - m_true[mj], axis=1) * 1000 * 0.30 / H
    focal_err = [abs(a.focal_px / b.focal_px - 1) * 100 for a, b in zip(res.cameras, s.cameras)]
    free = res.marker_std_m[mj] > 0  # the components a convention fixes have neither error nor spread
    z = np.concatenate([(res.bone_length_m[bones] - L_true[bones]) / res.bone_std_m[bones],
                        (res.marker_offset_m[mj] - m_true[mj])[free] / res.marker_std_m[mj][free],
                        [(a.focal_px - b.focal_px) / sd for a, b, sd in zip(res.cameras, s.cameras, res.focal_std_px)]])
    rig_err = [math.degrees(np.linalg.norm(compact_axis_angle_from_matrix(res.R_rig[c].T @ s.R_rig[c])))
               for c in range(1, cameras)]
    out = {"seed": seed, "seconds": seconds, "rms_px": res.rms_px, "iterations": res.iterations,
           "bone_err_pct": bone_err.tolist(), "marker_err_mm": marker_err.tolist(), "focal_err_pct": focal_err,
           "rig_err_deg": rig_err, "z": z.tolist(), "unconstrained": [e.name for e in res.unconstrained]}
    if replay:
        poses = held_poses(truth, np.random.default_rng([seed, 7]), REPLAY_FRAMES)
        prng = np.random.default_rng([seed, 8])
        true_rig = (s.R_rig, s.t_rig) if cameras > 1 else None
        meas_rig = (res.R_rig, res.t_rig) if cameras > 1 else None
        out["replay_true_pct"], _ = _replay_error(truth, s, truth, s.cameras, true_rig, prng, poses)
        prng = np.random.default_rng([seed, 8])
        out["replay_measured_pct"], _ = _replay_error(truth, s, res.puppet, res.cameras, meas_rig, prng, poses)
        prng = np.random.default_rng([seed, 8])  # the true puppet with the measured cameras: the cameras' share
        out["replay_cameras_pct"], _ = _replay_error(truth, s, truth, res.cameras, meas_rig, prng, poses)
        prng = np.random.default_rng([seed, 8])
        out["replay_template_pct"], _ = _replay_error(truth, s, base, guess, None, prng, poses)
    return out


def run(base: Puppet, config: SelfcalBenchConfig, *, progress=False, rows=ROWS):
    from ..progress import Progress

    report = {"config": config.__dict__, "rows": []}
    with Progress(len(rows) * config.puppets, desc="selfcal", disable=not progress) as bar:
        for cameras, shots, frame_sets in rows:
            runs = []
            for k in range(config.puppets):
                runs.append(run_one(base, config.seed + k, cameras, shots, frame_sets, noise_px=config.noise_px,
                                    replay=config.replay, rendered=config.rendered, renderer=config.renderer))
                bar.update(1)
            ok = [r for r in runs if "failed" not in r]
            row = {"cameras": cameras, "shots": shots, "frame_sets": frame_sets, "runs": runs,
                   "failed": len(runs) - len(ok)}
            if ok:
                be = np.concatenate([r["bone_err_pct"] for r in ok])
                me = np.concatenate([r["marker_err_mm"] for r in ok])
                z = np.concatenate([r["z"] for r in ok])
                row.update({
                    "bone_median_pct": float(np.median(be)), "bone_max_pct": float(be.max()),
                    "marker_median_mm": float(np.median(me)), "marker_max_mm": float(me.max()),
                    "focal_max_pct": float(max(max(r["focal_err_pct"]) for r in ok)),
                    "rig_max_deg": float(max((max(r["rig_err_deg"]) for r in ok if r["rig_err_deg"]),
                                             default=math.nan)),
                    "z_rms": float(np.sqrt(np.mean(z ** 2))), "z_beyond_3_pct": float(np.mean(np.abs(z) > 3) * 100),
                    "seconds_median": float(np.median([r["seconds"] for r in ok])),
                    "seconds_max": float(max(r["seconds"] for r in ok)),
                })
                for key in ("replay_true_pct", "replay_measured_pct", "replay_cameras_pct", "replay_template_pct"):
                    vals = [r[key] for r in ok if key in r]
                    row[key] = float(np.nanmedian(vals)) if vals else math.nan
            report["rows"].append(row)
    return report


def format_table(report):
    head = (f"{'cams':>4} {'shots':>5} {'sets':>4} | {'bone % H med/max':>16} | {'marker mm med/max':>17} | "
            f"{'focal %':>7} | {'rig deg':>7} | {'z rms/>3':>8} | {'time s':>6} | {'replay % H true/meas/cams/template':>34}")
    lines = [head, "-" * len(head)]
    for r in report["rows"]:
        if "bone_median_pct" not in r:
            lines.append(f"{r['cameras']:>4} {r['shots']:>5} {r['frame_sets']:>4} | all {r['failed']} failed")
            continue
        lines.append(
            f"{r['cameras']:>4} {r['shots']:>5} {r['frame_sets']:>4} | {r['bone_median_pct']:7.3f}/{r['bone_max_pct']:<8.3f}"
            f" | {r['marker_median_mm']:7.2f}/{r['marker_max_mm']:<9.2f} | {r['focal_max_pct']:7.2f} | "
            f"{r['rig_max_deg']:7.3f} | {r['z_rms']:4.2f}/{r['z_beyond_3_pct']:<3.0f} | {r['seconds_max']:6.2f} | "
            + (f"{r['replay_true_pct']:7.3f}/{r['replay_measured_pct']:6.3f}/{r['replay_cameras_pct']:6.3f}/"
               f"{r['replay_template_pct']:6.3f}" if report["config"].get("replay", True) else f"{'(not run)':>34}")
            + (f"  ({r['failed']} failed)" if r["failed"] else ""))
    lines.append("bone and marker errors in the measurement's convention; marker mm at 30 cm scale; focal: max "
                 "over cameras")
    lines.append("z: each bone's, marker offset's and focal length's error over the std the calibration reported for "
                 "it, rms and % beyond 3 (about 1 and 0: the errors are what the poses and the noise allow)")
    lines.append("time: the slowest calibration; replay: median over puppets of the mean error of joint centres and "
                 "markers, with the true puppet and cameras, the measured ones, the true puppet with the measured "
                 "cameras, and the template with the 60 degree guess")
    c = report["config"]
    by = " by Blender's Cycles" if c.get("renderer") == "blender" else ""
    lines.append(f"points: drawn as images{by} and detected (hidden markers missing)" if c.get("rendered") else
                 f"points: the exact projections with {c['noise_px']:g} px Gaussian noise, every marker seen")
    return "\n".join(lines)
