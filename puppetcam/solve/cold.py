"""The cold start's orchestration: which cameras anchor the figure, in which order things are estimated.

1. The *core* (:meth:`~puppetcam.model.puppet.Puppet.core_markers`): the markers nearest the root in DOFs (for the mannequin the seven rigid torso
   markers). Every camera that sees at least four of them gets its view by PnP (:mod:`.init`); a core that is
   not rigid (a puppet with a spine joint) is first fitted on its own from there.
2. All markers are triangulated under each ranked combination of views, limb angles follow analytically and
   the LM solver polishes; the first good fit wins.
3. Cameras that see too little of the core join afterwards: the figure found by the others gives them a PnP
   model of all their markers. With one anchoring camera, its ranked one-camera hypotheses are tried in turn.
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import replace

import numpy as np

from . import init
from .fitter import Fitter, failed_result
from .single_view import rank_distinct, solve_single_view
from .state import State

log = logging.getLogger(__name__)
MAX_STARTS = 3


def _anchored_states(fitter: Fitter, core, rigid):
    """Start states from the core's views, best combination first (lazily: most solves need one), each with
    what it takes to flip its guessed limb depths: (state, (points, R, t, {row: other side's point}))."""
    skel, problem = fitter.skel, fitter.problem
    P_rest = skel.rest_markers
    combos = init.torso_hypotheses(skel, problem.uv, problem.observed, core, P_rest[core],
                                   R_cam_from_rig=problem.R_cam_from_rig, t_cam_from_rig=problem.t_cam_from_rig,
                                   locked=problem.locked)
    core_mask = np.zeros(problem.observed.shape, dtype=bool)
    core_mask[:, core] = True
    for _, R, t, points in combos:
        if not rigid:
            # fit the core's own DOFs (a spine, say) before trusting its views for triangulation
            core_fit = Fitter(fitter.puppet, problem.with_observed(core_mask), fitter.options)
            out = core_fit.fit(fitter.state(_rest(fitter), R, t))
            R, t = core_fit.camera_transforms(out.state)
            points, _ = init.triangulate(problem.uv, problem.observed, R, t)
        points = points.copy()
        others = init.complete_from_single_views(skel, points, problem.uv, problem.observed, R, t)
        R_local, hinge = init.pose_from_points(skel, points)
        Rb, tb = fitter.blocks_from_cameras(R, t)
        yield State(R_local, hinge, Rb, tb), (points, R, t, others)


def _rest(fitter):
    from ..model.kinematics import rest_pose

    return rest_pose(fitter.puppet)


def _best_fit(fitter: Fitter, starts):
    """The best LM outcome over (state, info) starts, tried in order until one fits: (outcome, info)."""
    best = None
    for state, info in itertools.islice(starts, MAX_STARTS):
        out = fitter.fit(state)
        if best is None or out.cost < best[0].cost:
            best = (out, info)
        if fitter.rms(out) <= fitter.options.max_rms_px:
            break
    return best


def _flipped_alternatives(fitter: Fitter, result, info):
    """The fit with each guessed limb depth flipped (single flips first, then pairs ...), ranked after it."""
    points, R, t, others = info
    rows = sorted(others)
    alternatives = []
    for k in range(1, len(rows) + 1):
        for flip in itertools.combinations(rows, k):
            if len(alternatives) >= fitter.options.n_hypotheses - 1:
                break
            trial = points.copy()
            for m in flip:
                trial[m] = others[m]
            R_local, hinge = init.pose_from_points(fitter.skel, trial)
            Rb, tb = fitter.blocks_from_cameras(R, t)
            alternatives.append(fitter.result(fitter.fit(State(R_local, hinge, Rb, tb)), method="cold"))
    return rank_distinct(fitter, [result] + alternatives, keep_first=True)


def _join_cameras(fitter: Fitter, anchors, sub_result):
    """Full start state: the anchors' views from ``sub_result``, the others by PnP on the figure it found."""
    problem, skel = fitter.problem, fitter.skel
    P = skel.marker_positions(sub_result.pose.R_local)
    R = np.empty((problem.n_cameras, 3, 3))
    t = np.empty((problem.n_cameras, 3))
    for k, c in enumerate(anchors):
        R[c], t[c] = sub_result.views[k].R_cam_from_root, sub_result.views[k].t_cam_from_root
    for c in range(problem.n_cameras):
        if c in anchors:
            continue
        rows = np.flatnonzero(problem.observed[c])
        cands = init.view_candidates(P[rows], problem.uv[c, rows]) if len(rows) >= 3 else []
        if not cands:
            return None
        R[c], t[c] = cands[0][0], cands[0][1]
    return fitter.state(sub_result.pose, R, t)


def cold_solve(fitter: Fitter):
    """The full cold start for two or more cameras (free views or locked rig)."""
    problem = fitter.problem
    core, rigid = list(fitter.skel.core_rows), fitter.skel.core_rigid
    seen = problem.observed[:, core].sum(axis=1)
    anchors = [int(c) for c in np.flatnonzero(seen >= init.MIN_PNP_POINTS)]
    n_obs = int(problem.observed.sum())
    if not anchors and problem.locked and (problem.observed[:, core].sum(axis=0) >= 2).sum() >= 3:
        anchors = list(range(problem.n_cameras))  # the torso triangulated through the rig places every camera
    if not anchors:
        locked = " and fewer than three are seen by two cameras" if problem.locked else ""
        return failed_result(problem, f"cold start found no view: no camera sees {init.MIN_PNP_POINTS} of the "
                                      f"torso markers ({', '.join(fitter.puppet.marker_names[m] for m in core)})"
                                      f"{locked}", n_obs, "cold")
    if not problem.free_views or len(anchors) == problem.n_cameras:
        best = _best_fit(fitter, _anchored_states(fitter, core, rigid))
        if best is None:
            return failed_result(problem, "cold start found no consistent views", n_obs, "cold")
        result = fitter.result(best[0], method="cold")
        if best[1][3] and fitter.options.n_hypotheses > 1:
            # limbs seen by one camera: offer their mirror twins, as for a single camera
            return replace(result, hypotheses=tuple(_flipped_alternatives(fitter, result, best[1])))
        return result

    # some cameras see too little of the torso: solve with the others first, then bring them in
    sub = fitter.for_cameras(anchors)
    if len(anchors) == 1:
        candidates = solve_single_view(sub).hypotheses
    else:
        candidates = [cold_solve(sub)]
    log.debug("cold start anchored on camera(s) %s, %d candidate(s)", anchors, len(candidates))
    states = ((s, None) for s in (_join_cameras(fitter, anchors, c) for c in candidates if c.pose is not None)
              if s is not None)
    best = _best_fit(fitter, states)
    if best is None:
        return failed_result(problem, "cold start could not place the cameras that see too few torso markers",
                             n_obs, "cold")
    return fitter.result(best[0], method="cold", extra_message=f"anchored on camera(s) {anchors}")
