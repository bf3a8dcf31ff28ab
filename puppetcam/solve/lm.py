"""Lowe's stabilised Gauss-Newton / Levenberg-Marquardt iteration.

Each step solves (J^T J + lambda^2 W^T W) x = J^T e, i.e. minimises ||J x - e||^2 + lambda^2 ||W x||^2,
where W = diag(1 / sigma) holds the prior standard deviations. lambda shrinks by a constant factor when the
residual falls; with Lowe's "risk factor" a step that raises the residual by less than that factor is still
taken (lambda unchanged), and only a larger rise is refused and makes lambda grow. After every step, hinge
angles far outside their range are brought back by multiples of 2*pi. The best state seen is returned.

The loop is compiled (numba) like the kernels it calls: a solve is a handful of iterations of microseconds
each, and Python's per-iteration overhead would otherwise dominate it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..model.kinematics import Skeleton
from . import kernel
from .prior_rows import prior_arrays, prior_rows
from .residuals import Problem, kernel_args
from .state import State

_MESSAGES = {
    0: "converged",
    1: "converged (no further gain)",
    2: "stopped at the iteration limit without converging",
    3: "lambda reached its maximum: no step lowers the residual",
    4: "a marker lies behind its camera at the start",
}


@dataclass(frozen=True)
class LMSettings:
    """Iteration constants. ``lambda_init`` is in the units of J (pixels per parameter unit) times sigma."""

    max_iterations: int = 100
    lambda_init: float = 3.0
    lambda_down: float = 0.3
    lambda_up: float = 10.0
    lambda_min: float = 1e-4
    lambda_max: float = 1e6
    risk: float = 1.02
    ftol: float = 1e-7  # relative cost change that counts as converged
    xtol: float = 1e-8  # largest correction that counts as converged
    stall: int = 3  # iterations without a gain of ftol on the best cost that count as converged
    huber_px: float | None = None


@dataclass
class LMOutcome:
    state: State
    cost: float
    iterations: int
    converged: bool
    message: str
    lambda_trace: list
    jacobian: np.ndarray | None  # J at the returned state (IRLS-weighted when robust)
    damping: np.ndarray | None  # lambda^2 W^T W diagonal at the end
    residual_px: np.ndarray | None  # (m, 2) unweighted residuals at the returned state


@njit(cache=True, nogil=True)
def _wrap_hinges(hinge_joints, hinge_limits, hinge_axes, R_local, hinge):
    for k in range(hinge_joints.shape[0]):
        i = hinge_joints[k]
        lo, hi = hinge_limits[k, 0], hinge_limits[k, 1]
        th = hinge[i]
        if lo <= th <= hi:
            continue
        centre = 0.5 * (lo + hi)
        wrapped = centre + ((th - centre + math.pi) % (2.0 * math.pi) - math.pi)
        dist_old = max(lo - th, 0.0) + max(th - hi, 0.0)
        dist_new = max(lo - wrapped, 0.0) + max(wrapped - hi, 0.0)
        if dist_new < dist_old - 1e-12:
            hinge[i] = wrapped
            a = hinge_axes[k]
            kernel._exp_so3(a[0] * wrapped, a[1] * wrapped, a[2] * wrapped, R_local[i])


@njit(cache=True, nogil=True)
def _linearise(sk, pb, pp, R_local, R_block, t_block, huber):
    """The image rows, then the pose prior's rows when it has limbs (puppetcam.solve.prior_rows); without
    them exactly the image linearisation."""
    e, J, cost, raw = kernel.linearise_robust(sk, pb, R_local, R_block, t_block, huber)
    if pp[0].shape[0] == 0 or not math.isfinite(cost):
        return e, J, cost, raw
    ep, Jp, cost_p = prior_rows(sk[kernel.SK_PARENT], sk[kernel.SK_OFFSET], sk[kernel.SK_DOF_JOINT],
                                sk[kernel.SK_DOF_AXIS], R_local, J.shape[1], *pp)
    return np.concatenate((e, ep)), np.concatenate((J, Jp)), cost + cost_p, raw


@njit(cache=True, nogil=True)
def _iterate(sk, pb, pp, R_local, hinge, R_block, t_block, w2, max_iterations, lambda_init, lambda_down,
             lambda_up, lambda_min, lambda_max, risk, ftol, xtol, stall, huber):
    ball_joints, ball_cols, hinge_joints, hinge_cols, hinge_axes, hinge_limits = sk[kernel.SK_RESIDUAL_FIELDS:]
    lam = lambda_init
    trace = np.empty(max_iterations)
    e, J, cost, raw = _linearise(sk, pb, pp, R_local, R_block, t_block, huber)
    best = (cost, R_local, hinge, R_block, t_block, J, raw)
    if not math.isfinite(cost):
        return best, 0, 4, trace[:0], lam
    code = 2
    it = 0
    since_best = 0
    n_trace = 0
    while it < max_iterations:
        it += 1
        since_best += 1
        if since_best > stall:
            code = 1  # risky steps can circle the optimum: no real gain for a while means we are there
            break
        x, ok = kernel.damped_step(J, e, lam * lam * w2)
        if not ok:
            lam = min(lam * lambda_up, lambda_max)
            trace[n_trace] = lam
            n_trace += 1
            continue
        cR, ch, cRb, ctb = kernel.retract(ball_joints, ball_cols, hinge_joints, hinge_cols, hinge_axes,
                                          R_local, hinge, R_block, t_block, x)
        _wrap_hinges(hinge_joints, hinge_limits, hinge_axes, cR, ch)
        e_new, J_new, cost_new, raw_new = _linearise(sk, pb, pp, cR, cRb, ctb, huber)
        step = np.max(np.abs(x))
        if cost_new < cost:
            small = (cost - cost_new) <= ftol * cost or step <= xtol
            R_local, hinge, R_block, t_block, e, J, cost = cR, ch, cRb, ctb, e_new, J_new, cost_new
            lam = max(lam * lambda_down, lambda_min)
            trace[n_trace] = lam
            n_trace += 1
            if cost < best[0] * (1.0 - ftol):
                since_best = 0
            if cost < best[0]:
                best = (cost, R_local, hinge, R_block, t_block, J, raw_new)
            if small:
                code = 0
                break
        elif cost_new <= risk * cost and math.isfinite(cost_new):
            # Lowe's risk factor: take a slight rise, keep lambda; the best state is kept apart
            R_local, hinge, R_block, t_block, e, J, cost = cR, ch, cRb, ctb, e_new, J_new, cost_new
            trace[n_trace] = lam
            n_trace += 1
            if step <= xtol:
                code = 0
                break
        else:
            Jx = J @ x
            if 2.0 * (e @ Jx) - Jx @ Jx <= ftol * cost:
                code = 0  # not even the linear model promises a gain
                break
            if lam >= lambda_max:
                code = 0 if step <= 1e3 * xtol else 3
                break
            lam = min(lam * lambda_up, lambda_max)
            trace[n_trace] = lam
            n_trace += 1
    return best, it, code, trace[:n_trace], lam


def levenberg_marquardt(skel: Skeleton, problem: Problem, state: State, w_prior, settings: LMSettings, *,
                        max_iterations=None, pose_prior_rows=None):
    """Iterate from ``state`` (not modified); returns an :class:`LMOutcome` with the best state seen.
    ``max_iterations`` overrides the settings' limit; ``pose_prior_rows``: the arrays of
    :func:`puppetcam.solve.prior_rows.prior_arrays` (None: no prior rows; the cost then is the image's alone)."""
    sk, pb = kernel_args(skel, problem)
    pp = no_prior_rows(skel) if pose_prior_rows is None else pose_prior_rows
    w2 = w_prior * w_prior
    huber = -1.0 if settings.huber_px is None else float(settings.huber_px)
    best, it, code, trace, lam = _iterate(
        sk, pb, pp, state.R_local.copy(), state.hinge.copy(), state.R_block.copy(), state.t_block.copy(), w2,
        int(settings.max_iterations if max_iterations is None else max_iterations),
        float(settings.lambda_init), float(settings.lambda_down), float(settings.lambda_up),
        float(settings.lambda_min), float(settings.lambda_max), float(settings.risk), float(settings.ftol),
        float(settings.xtol), int(settings.stall), huber)
    cost, R_local, hinge, R_block, t_block, J, raw = best
    if code == 4:
        return LMOutcome(state, math.inf, 0, False, _MESSAGES[4], [], None, None, None)
    out_state = State(R_local.copy(), hinge.copy(), R_block.copy(), t_block.copy())
    return LMOutcome(out_state, float(cost), int(it), code in (0, 1), _MESSAGES[code], list(trace), J,
                     lam * lam * w2, raw)


def no_prior_rows(skel: Skeleton):
    """The empty prior arrays (cached on the skeleton)."""
    pp = skel.__dict__.get("_no_prior_rows")
    if pp is None:
        pp = skel._no_prior_rows = prior_arrays(skel, None, 0.0)
    return pp
