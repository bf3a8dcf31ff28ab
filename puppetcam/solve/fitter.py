"""What one solve shares: skeleton, problem, prior weights, settings, and turning an LM outcome into a result."""

from __future__ import annotations

import math

import numpy as np

from ..model.kinematics import Pose, Skeleton
from ..model.pose_prior import pose_prior_for
from ..model.puppet import Puppet
from ..model.views import View
from . import kernel
from .limits import canonicalise
from .lm import LMSettings, levenberg_marquardt
from .prior_rows import prior_arrays
from .result import SolveResult, SolverOptions
from .state import State, n_params, prior_weights

_SKELETONS = {}
MIN_NOISE_PX = 0.5


def skeleton(puppet: Puppet) -> Skeleton:
    """The compiled skeleton of a puppet, cached by identity (puppets are immutable)."""
    key = id(puppet)
    hit = _SKELETONS.get(key)
    if hit is None or hit.puppet is not puppet:
        hit = _SKELETONS[key] = Skeleton(puppet)
        if len(_SKELETONS) > 32:
            _SKELETONS.pop(next(iter(_SKELETONS)))
    return hit


def failed_result(problem, message, n_obs, method):
    C, M = problem.observed.shape
    return SolveResult(False, message, None, (None,) * C, math.nan, np.full((C, M), np.nan), 0, False, (),
                       np.zeros(0), np.zeros(0), n_obs, method=method)



def joint_position_std(skel, state, covariance):
    """Per joint, the standard deviation (metres, RMS over x, y, z) of its position in the root frame that the
    internal DOFs' ``covariance`` (D, D) gives, through dp/dtheta = a x (p - o). A direction no image can see
    (the twist of a straight limb) moves no joint, so it adds nothing here, unlike in the angles' deviations."""
    if not np.all(np.isfinite(covariance)):
        return np.full(len(skel.parent), np.nan)
    R_world, origin = skel.forward(state.R_local)
    var = kernel.joint_position_variance(R_world, origin, skel.dof_joint, skel.dof_axis, skel.descendant,
                                         np.ascontiguousarray(covariance))
    return np.sqrt(np.clip(var, 0.0, None))


class Fitter:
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
        self.prior_rows = None
        if options.pose_prior_weight_px > 0:
            prior = pose_prior_for(puppet, options.pose_prior)
            if prior is not None:
                self.prior_rows = prior_arrays(self.skel, prior, options.pose_prior_weight_px)

    def too_few_markers(self):
        """The failed result when the markers give fewer measurements than the fit has unknowns, else None."""
        n_obs = int(self.problem.obs_camera.size)
        n_unknown = n_params(self.skel, self.problem.n_blocks)
        if 2 * n_obs < n_unknown:
            return failed_result(self.problem, f"too few markers: {n_obs} marker observations give {2 * n_obs} "
                                               f"measurements for {n_unknown} unknowns", n_obs, "none")
        return None

    def fit(self, state, *, max_iterations=None):
        return levenberg_marquardt(self.skel, self.problem, state, self.w, self.settings,
                                   max_iterations=max_iterations, pose_prior_rows=self.prior_rows)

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
        position_std = np.full(len(skel.parent), np.nan)
        if outcome.residual_px is not None:
            r2 = np.einsum("mk,mk->m", outcome.residual_px, outcome.residual_px)
            per_marker[problem.obs_camera, problem.obs_marker] = np.sqrt(r2)
            rms = math.sqrt(r2.mean()) if n_obs else math.nan
            if n_obs:
                # the posterior covariance of the fit with its prior: cost |e|^2 / s^2 + |W dx|^2, so
                # s^2 (J^T J + s^2 W^T W)^-1, s^2 the residual variance. A DOF no marker constrains is then as
                # uncertain as its prior says (not unbounded, as with the LM's own shrinking damping). With no
                # more measurements than unknowns the variance cannot be estimated from the residuals: the mean
                # square residual stands in, at least the (0.5 px)^2 of a good detection
                dof = 2 * n_obs - n
                s2 = float(r2.sum()) / dof if dof > 0 else max(float(r2.mean()), MIN_NOISE_PX ** 2)
                diag, internal = kernel.inverse_parts(outcome.jacobian, s2 * self.w ** 2, skel.n_internal)
                std = np.sqrt(np.clip(diag, 0, None) * s2)
                position_std = joint_position_std(skel, state, internal * s2)
        counts = skel.dof_count
        var = np.bincount(skel.dof_joint, weights=std[:skel.n_internal] ** 2, minlength=len(counts))
        joint_std = np.degrees(np.sqrt(np.divide(var, counts, out=np.zeros(len(counts)), where=counts > 0)))
        ok = bool(math.isfinite(rms) and rms <= self.options.max_rms_px)
        if ok:
            message = "converged" if outcome.converged else outcome.message
        else:
            message = (f"poor fit: RMS {rms:.2f} px exceeds {self.options.max_rms_px:.2f} px"
                       if math.isfinite(rms) else "no valid fit: " + outcome.message)
        ambiguous = ()
        if C > 1:
            once = (problem.observed.sum(axis=0) == 1) & ~skel.rigid_markers
            ambiguous = tuple(self.puppet.marker_names[m] for m in np.flatnonzero(once))
            if ambiguous:
                message += f"; seen by one camera only, so their depth is a guess: {', '.join(ambiguous)}"
        if extra_message:
            message += "; " + extra_message
        R, t = self.camera_transforms(state)
        views = tuple(View(R[c], t[c]) for c in range(C))
        root = None if problem.free_views else View(state.R_block[0], state.t_block[0])
        return SolveResult(ok, message, Pose(state.R_local, state.hinge), views, rms, per_marker,
                           outcome.iterations, outcome.converged, tuple(outcome.lambda_trace), std, joint_std,
                           n_obs, root_in_rig=root, flipped_joints=flipped, hypotheses=hypotheses, method=method,
                           ambiguous_markers=ambiguous, joint_std_mm=position_std * 1000.0)

    def camera_transforms(self, state):
        """Per-camera camera-from-root (C, 3, 3), (C, 3) of a state."""
        problem = self.problem
        R = problem.R_cam_from_rig @ state.R_block[problem.cam_block]
        t = np.einsum("cij,cj->ci", problem.R_cam_from_rig, state.t_block[problem.cam_block]) + problem.t_cam_from_rig
        return R, t

    def blocks_from_cameras(self, R, t):
        """Pose blocks from per-camera camera-from-root transforms (locked rig: the first camera's)."""
        problem = self.problem
        if problem.free_views:
            return R.copy(), t.copy()
        Rc0, tc0 = problem.R_cam_from_rig[0], problem.t_cam_from_rig[0]
        return (Rc0.T @ R[0])[None], (Rc0.T @ (t[0] - tc0))[None]



    def for_cameras(self, cameras):
        """A fitter for the same frame-set seen by a subset of the cameras (free views only)."""
        return Fitter(self.puppet, self.problem.for_cameras(cameras), self.options)

    def state(self, pose: Pose, R_cam, t_cam):
        """Start state from an internal pose and per-camera camera-from-root transforms (C, 3, 3), (C, 3)."""
        Rb, tb = self.blocks_from_cameras(np.asarray(R_cam, float), np.asarray(t_cam, float))
        return State.from_pose(pose, Rb, tb)
