"""``puppetcam bench shots``: one camera, several shots of a held pose (issue 13, parts 6b and 6c).

(b) Two shots 20, 45 and 90 degrees apart and three shots 45 degrees apart, by the camera moving around the figure
(orbit) and by the figure turning on a turntable: ``right_first_time`` (every marker of the first answer within
5 % of the height of the truth), ``median_error_pct_height`` (the median over problems of the median marker
error) and the solve time (the joint fit alone, and with the held-pose check).
(c) The held-pose check on the same geometries: the share of sets flagged when a limb moved between two shots by
5 % and 10 % of the height (``detected``), and of truly held sets (``false_alarms``); a detection counts when it
names a marker that moved; ``right_pair_10pct`` is the share of flagged 10 % moves whose every finding names a
pair of shots the move happened between. ``rendered`` more orbit sets are drawn as images and detected (the detector's noise
and misses instead of Gaussian noise). Poses are uniform within the joint limits (random_pose), 640x480, f = 600 px,
``noise_px`` Gaussian pixel noise.
The ``rig`` rows are a locked rig of two cameras 40 degrees apart firing together plus one hand-held shot 45
degrees further (:func:`puppetcam.synth.shots.rig_shots`), solved with the rig locked (``rig``) and, for
comparison, with every shot a free view (``rig free``); their moves happen before the hand-held shot.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np

from ..model.kinematics import Skeleton
from ..model.puppet import Puppet
from ..shots import HeldPoseOptions, fit_shots, solve_shots
from ..synth.shots import orbit_shots, rig_shots, turntable_shots

RIGHT_PCT = 5.0
GEOMETRIES = (("orbit", 2, 20.0), ("orbit", 2, 45.0), ("orbit", 2, 90.0), ("orbit", 3, 45.0),
              ("turntable", 2, 45.0), ("turntable", 3, 45.0), ("rig", 3, 40.0), ("rig free", 3, 40.0))
MOVES = (0.05, 0.10)
RENDERED_GEOMETRIES = ((2, 45.0), (3, 45.0))


@dataclass(frozen=True)
class ShotsBenchConfig:
    problems: int = 200
    seed: int = 1000  # the check's thresholds were tuned on seeds 0-199: measure elsewhere
    noise_px: float = 0.5
    rendered: int = 40  # shot sets per geometry drawn as images and detected (0: none)


def _errors_pct(skel, puppet, result, truth_pose):
    P = skel.marker_positions(result.pose.R_local)
    return np.linalg.norm(P - skel.marker_positions(truth_pose.R_local), axis=1) / puppet.height_m * 100.0


def _maker(kind):
    if kind in ("orbit", "turntable"):
        return orbit_shots if kind == "orbit" else turntable_shots

    def make(puppet, rng, *, n_shots, spacing_deg, noise_px, move_fraction=0.0):
        return rig_shots(puppet, rng, rig_deg=spacing_deg, hand_shots=n_shots - 2, hand_spacing_deg=45.0,
                         noise_px=noise_px, move_fraction=move_fraction)
    return make


def run(puppet: Puppet, config: ShotsBenchConfig, *, progress=False):
    """Every geometry on ``config.problems`` seeded shot sets; the JSON-ready report."""
    skel = Skeleton(puppet)
    held = HeldPoseOptions(noise_px=config.noise_px)
    rows = []
    for kind, n, spacing in GEOMETRIES:
        make = _maker(kind)
        right, err, t_solve, t_check, false_alarm = [], [], [], [], []
        caught = {f: [] for f in MOVES}
        placed = []
        for k in range(config.problems):
            seed = config.seed + k
            s = make(puppet, np.random.default_rng(seed), n_shots=n, spacing_deg=spacing, noise_px=config.noise_px)
            rig = s.rig if kind == "rig" else None
            t0 = time.perf_counter()
            out = solve_shots(puppet, s.shot_set, held=held, rig=rig)
            t_check.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            fit_shots(puppet, s.shot_set, rig=rig)
            t_solve.append(time.perf_counter() - t0)
            if out.result.pose is None:
                right.append(False)
                err.append(np.inf)
            else:
                e = _errors_pct(skel, puppet, out.result, s.pose)
                right.append(bool(out) and e.max() <= RIGHT_PCT)
                err.append(float(np.median(e)))
            false_alarm.append(bool(out.moved))
            for f in MOVES:
                m = make(puppet, np.random.default_rng([seed, int(f * 1000)]), n_shots=n, spacing_deg=spacing,
                         noise_px=config.noise_px, move_fraction=f)
                o = solve_shots(puppet, m.shot_set, held=held, rig=rig and m.rig)
                named = {j for mv in o.moved for j in mv.joints}
                # a fit that fails outright is caught too: the shots cannot be one pose
                caught[f].append((not o) or bool(named & set(m.moved_markers)))
                if f == 0.10 and o.moved:
                    # every finding between a shot before the move and one after it
                    placed.append(all(mv.shots[0] < m.moved_before <= mv.shots[1] for mv in o.moved))
        rows.append({"geometry": kind, "shots": n, "spacing_deg": spacing,
                     "right_first_time": float(np.mean(right)),
                     "median_error_pct_height": float(np.median(err)),
                     "median_solve_ms": float(np.median(t_solve) * 1e3),
                     "median_solve_and_check_ms": float(np.median(t_check) * 1e3),
                     "false_alarms": float(np.mean(false_alarm)),
                     "right_pair_10pct": float(np.mean(placed)) if placed else float("nan"),
                     **{f"detected_{round(f * 100)}pct": float(np.mean(caught[f])) for f in MOVES}})
        if progress:
            print(f"{kind} {n} x {spacing:g} deg done", flush=True)
    rendered = [_rendered_row(puppet, skel, config, held, n, spacing) for n, spacing in RENDERED_GEOMETRIES
                if config.rendered]
    return {"config": {**asdict(config), "puppet": puppet.name, "right_within_pct_height": RIGHT_PCT,
                       "held_pose_options": asdict(held)},
            "rows": rows, "rendered_rows": rendered}


def _rendered_row(puppet, skel, config, held, n, spacing):
    """Orbit shot sets drawn as webcam images (plain background) and detected with the puppet's own colours:
    the detector's noise instead of Gaussian noise, and its misses. Poses are key poses (within 55 % of the joint
    ranges, as the samples use) so the figure does not hide half its markers from every side."""
    from ..markers.detector import MarkerDetector
    from ..markers.profile import default_profile
    from ..model.kinematics import pose_from_angles
    from ..shots import ShotSet
    from ..synth.motion import key_poses
    from ..synth.shots import render_shots

    detector = MarkerDetector(default_profile(puppet), puppet.marker_names)
    right, err, alarms, failed = [], [], [], 0
    for k in range(config.rendered):
        rng = np.random.default_rng([config.seed + k, 7])
        pose = pose_from_angles(puppet, key_poses(puppet, rng, 1)[0])
        s = orbit_shots(puppet, rng, n_shots=n, spacing_deg=spacing, pose=pose)
        images, _ = render_shots(puppet, s, rng)
        try:
            shots = ShotSet(tuple(sh.replace(points_px=detector.detect(im).points_px)
                                  for sh, im in zip(s.shot_set, images)))
        except ValueError:  # a shot with no marker found
            failed += 1
            right.append(False)
            continue
        out = solve_shots(puppet, shots, held=held)
        if out.result.pose is None:
            right.append(False)
            continue
        e = _errors_pct(skel, puppet, out.result, s.pose)
        right.append(bool(out) and e.max() <= RIGHT_PCT)
        err.append(float(np.median(e)))
        alarms.append(bool(out.moved))
    return {"geometry": "orbit, rendered", "shots": n, "spacing_deg": spacing, "sets": config.rendered,
            "right_first_time": float(np.mean(right)),
            "median_error_pct_height": float(np.median(err)) if err else float("nan"),
            "false_alarms": float(np.mean(alarms)) if alarms else float("nan"), "undetected_sets": failed}


def format_table(report):
    head = (f"{'geometry':<10} {'shots':>5} {'deg':>4} {'right 1st':>9} {'med err%h':>9} {'solve ms':>8} "
            f"{'+check ms':>9} {'moved 5%':>8} {'moved 10%':>9} {'pair 10%':>8} {'false al.':>9}")
    lines = [head, "-" * len(head)]
    for r in report["rows"]:
        lines.append(f"{r['geometry']:<10} {r['shots']:>5} {r['spacing_deg']:>4.0f} {r['right_first_time']:>9.1%} "
                     f"{r['median_error_pct_height']:>9.3f} {r['median_solve_ms']:>8.2f} "
                     f"{r['median_solve_and_check_ms']:>9.2f} {r['detected_5pct']:>8.1%} {r['detected_10pct']:>9.1%} "
                     f"{r['right_pair_10pct']:>8.1%} {r['false_alarms']:>9.1%}")
    for r in report.get("rendered_rows", ()):
        lines.append(f"{'rendered':<10} {r['shots']:>5} {r['spacing_deg']:>4.0f} {r['right_first_time']:>9.1%} "
                     f"{r['median_error_pct_height']:>9.3f} {'':>8} {'':>9} {'':>8} {'':>9} {'':>8} {r['false_alarms']:>9.1%}")
    c = report["config"]
    lines.append(f"{c['problems']} sets per geometry from seed {c['seed']}, {c['noise_px']} px noise; right = every "
                 f"marker within {c['right_within_pct_height']:g} % of the height")
    if report.get("rendered_rows"):
        lines.append(f"rendered: {c['rendered']} orbit sets per row drawn as images (key poses) and detected with the "
                     "puppet's colours")
    return "\n".join(lines)
