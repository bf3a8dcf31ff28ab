"""Which blob is which joint when several joints share a marker colour.

The blobs of one colour and the joints wearing it form an assignment problem: minimise the summed distance
from each joint's predicted projection (the previous frame's solve, say) to its blob, each blob used once, a
joint left unassigned when no blob lies within ``gate_px``. An assignment is reported *ambiguous* for a joint
when another assignment, differing in that joint's blob, costs less than ``margin_px`` more: then the caller
gets NaN for the joint rather than a coin toss.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

_BIG = 1e9


@dataclass(frozen=True)
class Assignment:
    """index : ndarray, shape (J,), int: the candidate of each joint, -1 when none.
    ambiguous : ndarray, shape (J,), bool: joints left unassigned because another assignment fits nearly as well.
    distance_px : ndarray, shape (J,): distance from prediction to the chosen candidate, NaN when none."""

    index: np.ndarray
    ambiguous: np.ndarray
    distance_px: np.ndarray


def _solve(cost, dummy):
    """Optimal assignment with one 'unassigned' column per row at cost ``dummy``: (total, choice per row)."""
    j, k = cost.shape
    padded = np.full((j, k + j), _BIG)
    padded[:, :k] = cost
    padded[np.arange(j), k + np.arange(j)] = dummy
    rows, cols = linear_sum_assignment(padded)
    total = float(padded[rows, cols].sum())
    choice = np.full(j, -1)
    choice[rows] = np.where(cols < k, cols, -1)
    return total, choice


def assign_by_prediction(candidates_px, predicted_px, *, gate_px=25.0, margin_px=3.0):
    """Assign candidates to joints by predicted position.

    candidates_px : ndarray, shape (K, 2), blob centres of one colour.
    predicted_px : ndarray, shape (J, 2), the predicted projections of the joints wearing it; a joint with a
        NaN prediction cannot be placed, so when candidates exist and any joint lacks a prediction, every
        joint of the colour is ambiguous (nothing says which blob is the unpredicted one's).
    """
    cand = np.asarray(candidates_px, dtype=float).reshape(-1, 2)
    pred = np.asarray(predicted_px, dtype=float).reshape(-1, 2)
    if gate_px <= 0 or margin_px < 0:
        raise ValueError(f"gate_px must be > 0 and margin_px >= 0, got {gate_px}, {margin_px}")
    n_j, n_k = len(pred), len(cand)
    index = np.full(n_j, -1)
    ambiguous = np.zeros(n_j, dtype=bool)
    dist = np.full(n_j, np.nan)
    if n_k == 0 or n_j == 0:
        return Assignment(index, ambiguous, dist)
    if not np.isfinite(pred).all():
        if n_j == 1 and n_k == 1:
            return Assignment(np.zeros(1, dtype=int), ambiguous, dist)  # one joint, one blob: nothing to decide
        return Assignment(index, np.ones(n_j, dtype=bool), dist)
    d = np.linalg.norm(pred[:, None, :] - cand[None, :, :], axis=2)
    cost = np.where(d <= gate_px, d, _BIG)
    best, choice = _solve(cost, gate_px)
    for j in range(n_j):
        c = choice[j]
        if c < 0:
            continue
        alt_cost = cost.copy()
        alt_cost[j, c] = _BIG
        # the alternative must give joint j another real blob: its 'unassigned' column is closed
        alt = _solve_forced(alt_cost, gate_px, j)
        if alt - best < margin_px:
            ambiguous[j] = True
    for j in range(n_j):
        if choice[j] >= 0 and not ambiguous[j]:
            index[j] = choice[j]
            dist[j] = d[j, choice[j]]
    return Assignment(index, ambiguous, dist)


def _solve_forced(cost, dummy, forced_row):
    """Total cost of the best assignment in which ``forced_row`` takes a real candidate (inf if impossible)."""
    j, k = cost.shape
    padded = np.full((j, k + j), _BIG)
    padded[:, :k] = cost
    padded[np.arange(j), k + np.arange(j)] = dummy
    padded[forced_row, k + forced_row] = _BIG
    rows, cols = linear_sum_assignment(padded)
    total = float(padded[rows, cols].sum())
    return np.inf if total >= _BIG else total
