"""Lowe's stabilised Gauss-Newton / Levenberg-Marquardt iteration.

Each step solves (J^T J + lambda^2 W^T W) x = J^T e, i.e. minimises ||J x - e||^2 + lambda^2 ||W x||^2,
where W = diag(1 / sigma) holds the prior standard deviations. lambda shrinks by a constant factor when the
residual falls; with Lowe's "risk factor" a step that raises the residual by less than that factor is still
taken (lambda unchanged), and only a larger rise is refused and makes lambda grow.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.kinematics import Skeleton
from . import kernel
from .limits import wrap_hinges
from .residuals import Problem, linearise
from .state import State, retract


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
    normal_matrix: np.ndarray | None  # J^T J + lambda^2 W^T W at the final state
    n_rows: int


def levenberg_marquardt(skel: Skeleton, problem: Problem, state: State, w_prior, settings: LMSettings):
    """Iterate from ``state`` (not modified); returns an :class:`LMOutcome` with the best state seen."""
    lam = settings.lambda_init
    w2 = w_prior * w_prior
    e, J, cost = linearise(skel, problem, state, huber_px=settings.huber_px)
    if e is None:
        return LMOutcome(state, np.inf, 0, False, "a marker lies behind its camera at the start", [], None, 0)
    best = (cost, state, e, J)
    trace = []
    converged = False
    message = f"stopped after {settings.max_iterations} iterations without converging"
    it = 0
    since_best = 0
    while it < settings.max_iterations:
        it += 1
        since_best += 1
        if since_best > settings.stall:
            # risky steps can circle the optimum: no real gain for a while means we are there
            converged, message = True, "converged (no further gain)"
            break
        x, ok = kernel.damped_step(J, e, lam * lam * w2)
        if not ok:
            lam = min(lam * settings.lambda_up, settings.lambda_max)
            trace.append(lam)
            continue
        cand = retract(skel, state, x)
        wrap_hinges(skel, cand)
        e_new, J_new, cost_new = linearise(skel, problem, cand, huber_px=settings.huber_px)
        step = float(np.max(np.abs(x)))
        if cost_new < cost:
            small = (cost - cost_new) <= settings.ftol * cost or step <= settings.xtol
            state, e, J, cost = cand, e_new, J_new, cost_new
            lam = max(lam * settings.lambda_down, settings.lambda_min)
            trace.append(lam)
            if cost < best[0] * (1.0 - settings.ftol):
                since_best = 0
            if cost < best[0]:
                best = (cost, state, e, J)
            if small:
                converged, message = True, "converged"
                break
        elif cost_new <= settings.risk * cost and np.isfinite(cost_new):
            # Lowe's risk factor: accept a slight rise, keep lambda; the best state is kept apart
            state, e, J, cost = cand, e_new, J_new, cost_new
            trace.append(lam)
            if step <= settings.xtol:
                converged, message = True, "converged"
                break
        else:
            Jx = J @ x
            predicted = float(2.0 * e @ Jx - Jx @ Jx)
            if predicted <= settings.ftol * cost:
                converged, message = True, "converged"
                break
            if lam >= settings.lambda_max:
                converged = step <= 1e3 * settings.xtol
                message = "converged" if converged else "lambda reached its maximum: no step lowers the residual"
                break
            lam = min(lam * settings.lambda_up, settings.lambda_max)
            trace.append(lam)
    cost, state, e, J = best
    A = J.T @ J + np.diag(lam * lam * w2)
    return LMOutcome(state, cost, it, converged, message, trace, A, e.size)
