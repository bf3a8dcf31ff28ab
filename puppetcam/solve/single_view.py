"""One camera: the depth of each limb is ambiguous, so return the few best distinct poses, ranked.

From one view a limb marker lies on its image ray at a known distance from its parent joint: the ray
meets that sphere twice (limb pointing toward or away from the camera). For each torso candidate we
enumerate both choices for every limb marker, score each limb by how far its joints fall outside their
limits, polish the best combinations with the LM solver and keep the distinct results, ranked by
reprojection error plus a limit penalty plus, when the puppet has the limbs of the pose prior learned from
real motion (:mod:`puppetcam.model.pose_prior`), its negative log-likelihood at ``ranking_weight_px`` pixels
per nat; the same prior helps pick which limb combinations are polished. Mirror twins fit the image equally
well: the ranking is only a suggestion, which is why the app shows them side by side.
"""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np

from ..model.kinematics import rest_pose
from ..model.pose_prior import pose_prior_for
from . import init
from .fitter import failed_result
from .state import State

LIMB_OPTIONS_MAX = 16
TORSO_CANDIDATES = 2
LIMIT_PENALTY_PX_PER_RAD = 20.0
FIT_GATE = 2.0  # see rank_distinct
SAME_POINT_M = 1e-3  # depth options of one marker closer than this are one
DISTINCT_FRACTION = 0.02  # poses whose markers all lie closer than this share of the height are the same


def _limbs(puppet, rigid_position):
    """Groups of joints hanging off the rigid torso, each in tree order."""
    top = {}
    for i, j in enumerate(puppet.joints):
        if rigid_position[i]:
            continue
        top[i] = top.get(j.parent, i) if not rigid_position[j.parent] else i
    groups = {}
    for i, root in top.items():
        groups.setdefault(root, []).append(i)
    return list(groups.values())


def _limb_options(puppet, limb, known, rays, reach=None):
    """Every combination of near/far depths for the limb's markers: list of {joint: camera-frame point}.

    reach : {joint: distances from its parent's point to try} (:func:`puppetcam.solve.init.limb_reaches`), default
    the bone's length (markers at the centres)."""
    options = [{}]
    for i in limb:
        j = puppet.joints[i]
        grown = []
        for opt in options:
            parent = opt.get(j.parent, known.get(j.parent))
            if parent is None or rays.get(i) is None:
                grown.append(opt)
                continue
            if reach is None:
                grown += [{**opt, i: X} for X in init.ray_sphere(rays[i], parent, float(np.linalg.norm(j.offset_m)))]
                continue
            points = []
            for radius in reach[i]:  # a marker off its joint's centre: several distances (init.limb_reaches)
                for X in init.ray_sphere(rays[i], parent, radius):
                    if all(np.linalg.norm(X - Y) > SAME_POINT_M for Y in points):
                        points.append(X)
            grown += [{**opt, i: X} for X in points]
        options = grown[:LIMB_OPTIONS_MAX]
    return options


def _start_states(fitter, R, t, n_starts):
    """Start states for one torso candidate (camera-from-root R, t), best-scored combinations first."""
    skel, problem, puppet = fitter.skel, fitter.problem, fitter.puppet
    prior = pose_prior_for(puppet, fitter.options.pose_prior)
    # per limb, radians of limit violation one nat of the prior is worth: the ranking's exchange rate
    prior_rad = prior.ranking_weight_px / LIMIT_PENALTY_PX_PER_RAD if prior else 0.0
    # a limb here starts below the torso-fixed ball joint: key the prior's limbs by their hinge
    prior_limb = {idx[1]: k for k, idx in enumerate(prior.check_puppet(puppet))} if prior else {}
    _, origin = skel.forward(rest_pose(puppet).R_local)
    rigid_position = np.array(puppet.rigid_joints())
    known = {i: R @ origin[i] + t for i in range(len(puppet.joints)) if rigid_position[i]}
    rays = {}
    for m, i in enumerate(puppet.marker_joints):
        if problem.observed[0, m] and not rigid_position[i]:
            ray = np.r_[problem.uv[0, m], 1.0]
            rays[i] = ray / np.linalg.norm(ray)
    row_of = {i: m for m, i in enumerate(puppet.marker_joints)}
    base = np.full((len(puppet.marker_joints), 3), np.nan)

    def points_of(assignments):
        pts = base.copy()
        for i, X in assignments.items():
            if i in row_of:
                pts[row_of[i]] = R.T @ (X - t)
        return pts

    per_limb = []  # per limb, per depth option: (limit score, limit + prior score, option)
    reach = init.limb_reaches(skel) if skel.has_marker_offsets else None
    for limb in _limbs(puppet, rigid_position):
        options = _limb_options(puppet, limb, known, rays, reach)
        poses = [init.pose_from_points(skel, points_of(opt)) for opt in options]
        limits = np.array([init.implausibility(skel, R_local, hinge) for R_local, hinge in poses])
        with_prior = limits.copy()
        if limb[0] in prior_limb and options:
            with_prior += prior_rad * prior.limb_nll(puppet, np.stack([R for R, _ in poses]))[:, prior_limb[limb[0]]]
        per_limb.append(list(zip(limits.tolist(), with_prior.tolist(), options)))
    everything = list(itertools.product(*per_limb))
    # the best combinations by the limits alone, then (with a prior) the best by limits and prior: a pose the
    # prior finds unlikely is still polished, so the prior only ever adds candidates
    combos = sorted(everything, key=lambda c: sum(s[0] for s in c))[:n_starts]
    if prior is not None:
        chosen = {id(c) for c in combos}
        combos += [c for c in sorted(everything, key=lambda c: sum(s[1] for s in c))[:n_starts] if id(c) not in chosen]
    for combo in combos:
        merged = {}
        for _, _, opt in combo:
            merged.update(opt)
        R_local, hinge = init.pose_from_points(skel, points_of(merged))
        Rb, tb = fitter.blocks_from_cameras(R[None], t[None])
        yield State(R_local, hinge, Rb, tb)


def solve_single_view(fitter):
    """Ranked distinct hypotheses for a one-camera problem; the best is returned with all in ``hypotheses``."""
    skel, problem = fitter.skel, fitter.problem
    rows = [m for m in skel.core_rows if problem.observed[0, m]]
    n_obs = int(problem.observed.sum())
    if len(rows) < init.MIN_PNP_POINTS:
        return failed_result(problem, f"one camera needs at least {init.MIN_PNP_POINTS} torso markers to place the "
                                f"figure; it sees {len(rows)}", n_obs, "single-view")
    candidates = init.view_candidates(skel.rest_markers[rows], problem.uv[0, rows])
    results = []
    # three torso markers fit each of P3P's solutions exactly: only the limbs can rank them, so try them all
    for R, t, _ in (candidates[:TORSO_CANDIDATES] if len(rows) > init.MIN_PNP_POINTS else candidates):
        for state in _start_states(fitter, R, t, fitter.options.n_hypotheses):
            out = fitter.fit(state)
            if np.isfinite(out.cost):
                results.append(fitter.result(out, method="single-view"))
    if not results:
        return failed_result(problem, "no single-view hypothesis could be fitted", n_obs, "single-view")

    distinct = rank_distinct(fitter, results)
    best = distinct[0]
    note = f"one camera: {len(distinct)} distinct hypotheses, ranked; limbs may be mirrored in depth"
    return replace(best, message=best.message + "; " + note, hypotheses=tuple(distinct))


def rank_distinct(fitter, results, *, keep_first=False):
    """Successful results ranked by :func:`ranking_scores`, without near-duplicates (all markers within 2 % of
    the height of a better one), at most ``n_hypotheses``. ``keep_first`` keeps ``results[0]`` in front
    whatever its score."""
    skel = fitter.skel
    head = list(results[:1]) if keep_first else []
    rest = list(results[len(head):])
    scores = ranking_scores(fitter, rest, pose_prior_for(fitter.puppet, fitter.options.pose_prior))
    # the prior ranks what the image cannot tell apart: a hypothesis fitting clearly worse than the best one
    # (RMS over FIT_GATE times the best) comes after every one that fits, however plausible
    rms = np.array([r.rms_px for r in rest])
    worse = rms > FIT_GATE * rms.min() if len(rest) else rms.astype(bool)
    rest = [rest[k] for k in np.lexsort((scores, worse))]
    # a hypothesis that does not fit the image is no alternative; keep the best one only if none fits
    ranked = [r for r in head + rest if r] or (head + rest)[:1]
    distinct = []
    for r in ranked:
        P = skel.marker_positions(r.pose.R_local)
        if all(np.linalg.norm(P - skel.marker_positions(d.pose.R_local), axis=1).max()
               > DISTINCT_FRACTION * fitter.puppet.height_m for d in distinct):
            distinct.append(r)
        if len(distinct) == fitter.options.n_hypotheses:
            break
    return distinct


def ranking_scores(fitter, results, prior, *, prior_weight_px=None):
    """What ranks one-view hypotheses (lower is better), in pixels, per result: ndarray, shape (len(results),).
    RMS reprojection error, plus :data:`LIMIT_PENALTY_PX_PER_RAD` per radian of implausibility (limit
    violation and a weak pull toward rest), plus ``prior_weight_px`` (default: the prior's
    ``ranking_weight_px``) per nat of the prior's negative log-likelihood when ``prior`` is not None."""
    skel = fitter.skel
    scores = np.array([r.rms_px + LIMIT_PENALTY_PX_PER_RAD * init.implausibility(skel, r.pose.R_local,
                                                                                 r.pose.hinge_angle)
                       for r in results], dtype=float)
    if prior is not None and len(results):
        w = prior.ranking_weight_px if prior_weight_px is None else prior_weight_px
        scores += w * prior.nll(fitter.puppet, np.stack([r.pose.R_local for r in results]))
    return scores
