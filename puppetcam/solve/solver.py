"""The public pose solver: validated inputs in, a :class:`SolveResult` out.

``solve`` fits the puppet to per-camera marker points from any number of uncalibrated (free views) or
rig-locked cameras. With a ``start`` (the previous frame's result) it iterates from there; otherwise it runs
the cold start of :mod:`puppetcam.solve.init`. One camera gives ranked hypotheses
(:mod:`puppetcam.solve.single_view`).
"""

from __future__ import annotations

import itertools
import logging
import math

import numpy as np

from ..model.camera import Intrinsics
from ..model.kinematics import Pose, Skeleton, rest_pose
from ..model.puppet import Puppet
from . import init as cold
from .limits import canonicalise, violations
from .lm import LMSettings, levenberg_marquardt
from . import kernel
from .residuals import Problem
from .result import Rig, SolveResult, SolverOptions, View
from .state import State, n_params, prior_weights

log = logging.getLogger(__name__)
_SKELETONS = {}


def skeleton(puppet: Puppet) -> Skeleton:
    """The compiled skeleton of a puppet, cached by identity (puppets are immutable)."""
    key = id(puppet)
    hit = _SKELETONS.get(key)
    if hit is None or hit.puppet is not puppet:
        hit = _SKELETONS[key] = Skeleton(puppet)
        if len(_SKELETONS) > 32:
            _SKELETONS.pop(next(iter(_SKELETONS)))
    return hit


def build_problem(puppet: Puppet, points_px, cameras, rig: Rig | None = None) -> Problem:
    """Check the inputs and turn pixel points into a :class:`Problem`.

    points_px : (C, M, 2) pixels in ``puppet.marker_names`` order, NaN where a marker is missing
    cameras : sequence of C :class:`Intrinsics`
    """
    pts = np.asarray(points_px, dtype=float)
    M = len(puppet.marker_joints)
    cameras = list(cameras)
    if pts.ndim == 2:
        pts = pts[None]
    if pts.ndim != 3 or pts.shape[1:] != (M, 2):
        raise ValueError(f"points_px must have shape (cameras, {M}, 2) for puppet {puppet.name!r} "
                         f"(markers {', '.join(puppet.marker_names)}), got {np.shape(points_px)}")
    C = pts.shape[0]
    if len(cameras) != C:
        raise ValueError(f"points_px holds {C} camera(s) but {len(cameras)} camera intrinsics were given")
    for c, cam in enumerate(cameras):
        if not isinstance(cam, Intrinsics):
            raise ValueError(f"cameras[{c}] must be an Intrinsics, got {type(cam).__name__}")
    if np.any(np.isinf(pts)):
        c, m, _ = np.argwhere(np.isinf(pts))[0]
        raise ValueError(f"points_px[{c}] has an infinite coordinate for marker {puppet.marker_names[m]!r}; "
                         "mark a missing marker with NaN")
    if rig is not None and rig.n_cameras != C:
        raise ValueError(f"the rig describes {rig.n_cameras} camera(s) but points_px holds {C}")
    uv = np.stack([cam.normalise(pts[c]) for c, cam in enumerate(cameras)])
    observed = np.all(np.isfinite(uv), axis=2)
    focal = np.array([cam.focal_px for cam in cameras])
    if rig is None:
        return Problem(uv, observed, focal, np.arange(C), np.tile(np.eye(3), (C, 1, 1)), np.zeros((C, 3)))
    return Problem(uv, observed, focal, np.zeros(C, dtype=int), np.array(rig.R_cam_from_rig),
                   np.array(rig.t_cam_from_rig))


def points_from_mapping(puppet: Puppet, per_camera):
    """(C, M, 2) points from a list of {joint name: (x, y)} dicts; unknown joint names raise ValueError."""
    out = np.full((len(per_camera), len(puppet.marker_joints), 2), np.nan)
    row = {name: m for m, name in enumerate(puppet.marker_names)}
    for c, mapping in enumerate(per_camera):
        for name, xy in mapping.items():
            if name not in row:
                raise ValueError(f"camera {c}: no marker {name!r} on puppet {puppet.name!r}; "
                                 f"its markers are {', '.join(puppet.marker_names)}")
            out[c, row[name]] = xy
    return out


def _failed(problem, message, n_obs, method):
    C, M = problem.observed.shape
    return SolveResult(False, message, None, (None,) * C, math.nan, np.full((C, M), np.nan), 0, False, (),
                       np.zeros(0), np.zeros(0), n_obs, method=method)


class _Fitter:
    """Everything one solve shares: skeleton, problem, prior weights and settings."""

    def __init__(self, puppet, problem, options: SolverOptions):
        self.puppet = puppet
        self.skel = skeleton(puppet)
        self.problem = problem
        self.options = options
        self.w = prior_weights(self.skel, problem.n_blocks,
                               sigma_view_rot=math.radians(options.sigma_view_rot_deg),
                               sigma_view_t=options.sigma_view_t_height * puppet.height_m)
        lm = options.lm
        self.settings = LMSettings(**{**lm.__dict__, "huber_px": options.huber_px})

    def fit(self, state, *, max_iterations=None):
        settings = self.settings
        if max_iterations is not None:
            settings = LMSettings(**{**settings.__dict__, "max_iterations": max_iterations})
        out = levenberg_marquardt(self.skel, self.problem, state, self.w, settings)
        return out

    def rms(self, outcome):
        if not np.isfinite(outcome.cost) or outcome.residual_px is None or not len(outcome.residual_px):
            return math.inf
        return math.sqrt(outcome.cost / len(outcome.residual_px))

    def result(self, outcome, *, method, extra_message="", hypotheses=()):
        skel, problem = self.skel, self.problem
        state = outcome.state.copy()
        # canonicalisation leaves every joint position, so the residuals too, where they are
        flipped = tuple(canonicalise(skel, state))
        C, M = problem.observed.shape
        per_marker = np.full((C, M), np.nan)
        n_obs = int(problem.obs_camera.size)
        rms = math.nan
        n = n_params(skel, problem.n_blocks)
        std = np.full(n, np.nan)
        if outcome.residual_px is not None:
            r2 = np.einsum("mk,mk->m", outcome.residual_px, outcome.residual_px)
            per_marker[problem.obs_camera, problem.obs_marker] = np.sqrt(r2)
            rms = math.sqrt(r2.mean()) if n_obs else math.nan
            if 2 * n_obs > n:
                # parameter covariance s^2 (J^T J + lambda^2 W^T W)^-1, s^2 the residual variance
                s2 = float(r2.sum()) / (2 * n_obs - n)
                std = np.sqrt(np.clip(kernel.inverse_diagonal(outcome.jacobian, outcome.damping), 0, None) * s2)
        counts = skel.dof_count
        var = np.bincount(skel.dof_joint, weights=std[:skel.n_internal] ** 2, minlength=len(counts))
        joint_std = np.degrees(np.sqrt(np.divide(var, counts, out=np.zeros(len(counts)), where=counts > 0)))
        ok = bool(np.isfinite(rms) and rms <= self.options.max_rms_px)
        if ok:
            message = "converged" if outcome.converged else outcome.message
        else:
            message = (f"poor fit: RMS {rms:.2f} px exceeds {self.options.max_rms_px:.2f} px"
                       if np.isfinite(rms) else "no valid fit: " + outcome.message)
        if extra_message:
            message += "; " + extra_message
        R = problem.R_cam_from_rig @ state.R_block[problem.cam_block]
        t = np.einsum("cij,cj->ci", problem.R_cam_from_rig, state.t_block[problem.cam_block]) + problem.t_cam_from_rig
        views = tuple(View(R[c], t[c]) for c in range(C))
        root = View(state.R_block[0], state.t_block[0]) if problem.cam_block.max() == 0 and C > 1 and \
            not np.allclose(problem.R_cam_from_rig, np.eye(3)) else None
        return SolveResult(ok, message, Pose(state.R_local, state.hinge), views, rms, per_marker,
                           outcome.iterations, outcome.converged, tuple(outcome.lambda_trace), std, joint_std,
                           n_obs, root_in_rig=root, flipped_joints=flipped, hypotheses=hypotheses, method=method)

    # -- starts ---------------------------------------------------------------------------------------

    def state_from(self, pose: Pose, R_block, t_block):
        return State.from_pose(pose, R_block, t_block)

    def cold_states(self):
        """Candidate start states from the torso and triangulated limbs, best first."""
        skel, problem = self.skel, self.problem
        rigid = list(self.puppet.rigid_root_markers())
        combos = cold.torso_hypotheses(skel, problem.uv, problem.observed, rigid, skel.rest_markers[rigid],
                                       R_cam_from_rig=problem.R_cam_from_rig, t_cam_from_rig=problem.t_cam_from_rig,
                                       locked=problem.n_blocks == 1 and problem.n_cameras > 1)
        for _, R, t, points in combos:  # lazily: most solves need only the first
            R_local, hinge = cold.pose_from_points(skel, points)
            Rb, tb = self.blocks_from_cameras(R, t)
            yield State(R_local, hinge, Rb, tb)

    def blocks_from_cameras(self, R, t):
        """Pose blocks from per-camera camera-from-root transforms (locked rig: the first camera's)."""
        problem = self.problem
        if problem.n_blocks == problem.n_cameras:
            return R.copy(), t.copy()
        Rc0, tc0 = problem.R_cam_from_rig[0], problem.t_cam_from_rig[0]
        return (Rc0.T @ R[0])[None], (Rc0.T @ (t[0] - tc0))[None]


def solve(puppet: Puppet, points_px, cameras, *, rig: Rig | None = None, start=None,
          options: SolverOptions | None = None) -> SolveResult:
    """Fit ``puppet`` to marker points seen by one or more cameras.

    points_px : (C, M, 2) pixels, rows in ``puppet.marker_names`` order, NaN where a marker is missing
    cameras : C :class:`~puppetcam.model.camera.Intrinsics` (``default_intrinsics`` when uncalibrated)
    rig : known relative camera poses (locked-rig mode: 6 root unknowns instead of 6 per camera)
    start : a previous :class:`SolveResult` (or ``(pose, views)``) to warm-start from; ``"neutral"`` runs the
        paper's plain method from the rest pose facing each camera (for comparison); None: the cold start
    Returns a :class:`SolveResult`; bad input raises ValueError, a failed fit returns a falsy result.
    """
    options = options or SolverOptions()
    problem = build_problem(puppet, points_px, cameras, rig)
    fitter = _Fitter(puppet, problem, options)
    n_obs = int(problem.observed.sum())
    n_unknown = n_params(fitter.skel, problem.n_blocks)
    if 2 * n_obs < n_unknown:
        return _failed(problem, f"too few markers: {n_obs} marker observations give {2 * n_obs} measurements "
                                f"for {n_unknown} unknowns", n_obs, "none")
    if problem.n_blocks == problem.n_cameras:
        few = [c for c in range(problem.n_cameras) if problem.observed[c].sum() < 3]
        if few:
            return _failed(problem, f"camera(s) {few} see fewer than 3 markers: their views are undetermined; "
                                    "leave them out of this solve", n_obs, "none")

    if isinstance(start, str):
        if start != "neutral":
            raise ValueError(f"start must be None, a SolveResult, (pose, views) or 'neutral', got {start!r}")
        # the paper's plain method: rest pose facing each camera, nothing else
        R, t = cold.neutral_views(problem.uv, problem.observed, fitter.skel.rest_markers)
        Rb, tb = fitter.blocks_from_cameras(R, t)
        return fitter.result(fitter.fit(State.from_pose(rest_pose(puppet), Rb, tb)), method="neutral")

    if start is not None:
        state = _warm_state(fitter, start)
        out = fitter.fit(state, max_iterations=options.warm_max_iterations)
        result = fitter.result(out, method="warm")
        if result or not options.cold_fallback:
            return result
        log.info("warm start failed (%s); trying a cold start", result.message)

    if problem.n_cameras == 1:
        from .single_view import solve_single_view
        return solve_single_view(fitter)

    best = None
    for state in itertools.islice(fitter.cold_states(), 3):
        out = fitter.fit(state)
        if best is None or out.cost < best.cost:
            best = out
        if fitter.rms(out) <= options.max_rms_px:
            break
    if best is None:
        return _failed(problem, "cold start found no view: every camera needs at least "
                                f"{cold.MIN_PNP_POINTS} torso markers", n_obs, "cold")
    return fitter.result(best, method="cold")


def _warm_state(fitter, start):
    if isinstance(start, SolveResult):
        if start.pose is None:
            raise ValueError("start is a failed SolveResult with no pose; solve cold instead (start=None)")
        pose, views = start.pose, start.views
    else:
        pose, views = start
    problem = fitter.problem
    if len(views) != problem.n_cameras or any(v is None for v in views):
        raise ValueError(f"start has {len(views)} view(s) for {problem.n_cameras} camera(s)")
    R = np.stack([v.R_cam_from_root for v in views])
    t = np.stack([v.t_cam_from_root for v in views])
    Rb, tb = fitter.blocks_from_cameras(R, t)
    return State.from_pose(pose, Rb, tb)


def limit_violation_deg(puppet: Puppet, pose: Pose):
    """Per-joint distance outside the joint limits in degrees: ndarray, shape (N,)."""
    return np.degrees(violations(skeleton(puppet), pose.R_local, pose.hinge_angle))
