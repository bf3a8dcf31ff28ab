"""The pose prior as residual rows of the LM fit: per limb, the best mixture component's Mahalanobis residual.

A mixture's negative log-likelihood is a log-sum-exp, not a sum of squares. As SMPLify does with its mixture
over CMU poses, the fit uses instead, per limb, the component that explains the limb best,
``min_k |z_k|^2 + c_k`` with ``z_k = L_k^-1 (f - mu_k)`` (``L_k`` the Cholesky factor of the covariance, ``f``
the limb's 6 bone-direction features of :mod:`puppetcam.model.pose_prior`) and ``c_k = log det cov_k -
2 log w_k`` (minus the smallest, so the cost stays positive): 6 rows ``s z_k`` per limb, with their analytic
Jacobian through ``du/dtheta = (I - u u^T) / |b| db/dtheta`` and the tree's ``dp/dtheta = a x (p - o)``.

The rows are scaled by ``s = weight_px`` so that they read as pixels: the cost is ``|e_image|^2 + s^2 sum
(|z|^2 + c)``. With ``s`` equal to the image noise sigma this is twice the negative log posterior (image
Gaussian at that sigma, prior as its best component); a smaller ``s`` makes the prior weaker. The component
is chosen anew at every linearisation (the cost is continuous where the choice switches).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..model.kinematics import Skeleton, forward

FEATURE_ROWS = 6


def prior_arrays(skel: Skeleton, prior, weight_px):
    """The prior as the compiled rows take it: (limb_index (L, 3) int, means (L, K, 6), L_inv (L, K, 6, 6),
    const (L, K), scale float, descendant (N, N) bool). ``prior`` None or ``weight_px`` 0 gives L = 0 (no
    rows). Components are padded to the largest K with a constant of +inf (never chosen)."""
    descendant = np.ascontiguousarray(skel.descendant, dtype=np.bool_)
    if prior is None or not weight_px > 0:
        return (np.zeros((0, 3), np.int64), np.zeros((0, 1, 6)), np.zeros((0, 1, 6, 6)), np.zeros((0, 1)), 0.0,
                descendant)
    idx = np.array(prior.check_puppet(skel.puppet), dtype=np.int64).reshape(-1, 3)
    K = max(len(m.weights) for m in prior.limbs)
    L = len(prior.limbs)
    means = np.zeros((L, K, FEATURE_ROWS))
    L_inv = np.tile(np.eye(FEATURE_ROWS), (L, K, 1, 1))
    const = np.full((L, K), np.inf)
    for k, m in enumerate(prior.limbs):
        inv, log_det = m._factors
        c = log_det - 2.0 * np.log(m.weights)
        kk = len(m.weights)
        means[k, :kk] = m.means
        L_inv[k, :kk] = inv
        const[k, :kk] = c - c.min()
    return idx, means, L_inv, const, float(weight_px), descendant


@njit(cache=True, nogil=True)
def prior_rows(parent, offset, dof_joint, dof_axis, R_local, n, limb_index, means, L_inv, const, scale,
               descendant):
    """(e (6L,), J (6L, n), cost) of the prior rows at R_local; e = -s z (measured 0 minus model), J = s dz/dx
    in the solver's tangent layout (the view blocks' columns are zero: the features live in the root frame)."""
    L = limb_index.shape[0]
    e = np.zeros(FEATURE_ROWS * L)
    J = np.zeros((FEATURE_ROWS * L, n))
    if L == 0:
        return e, J, 0.0
    R_world, origin = forward(parent, offset, R_local)
    D = dof_joint.shape[0]
    K = means.shape[1]
    cost = 0.0
    f = np.empty(FEATURE_ROWS)
    dF = np.zeros((FEATURE_ROWS, D))
    ax = np.empty(3)
    for l in range(L):
        ball, hinge, end = limb_index[l, 0], limb_index[l, 1], limb_index[l, 2]
        dF[:, :] = 0.0
        for s in range(2):
            a, b = (ball, hinge) if s == 0 else (hinge, end)
            v = origin[b] - origin[a]
            length = np.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
            u = v / length
            for q in range(3):
                f[3 * s + q] = u[q]
            for d in range(D):
                jt = dof_joint[d]
                if not descendant[jt, b]:
                    continue
                for q in range(3):
                    ax[q] = R_world[jt, q, 0] * dof_axis[d, 0] + R_world[jt, q, 1] * dof_axis[d, 1] \
                        + R_world[jt, q, 2] * dof_axis[d, 2]
                # d(o_b - o_a): the rotation moves o_b, and o_a too when it lies below the DOF's joint
                pb = origin[b] - origin[jt]
                db = np.empty(3)
                db[0] = ax[1] * pb[2] - ax[2] * pb[1]
                db[1] = ax[2] * pb[0] - ax[0] * pb[2]
                db[2] = ax[0] * pb[1] - ax[1] * pb[0]
                if descendant[jt, a] and a != jt:
                    pa = origin[a] - origin[jt]
                    db[0] -= ax[1] * pa[2] - ax[2] * pa[1]
                    db[1] -= ax[2] * pa[0] - ax[0] * pa[2]
                    db[2] -= ax[0] * pa[1] - ax[1] * pa[0]
                ub = u[0] * db[0] + u[1] * db[1] + u[2] * db[2]
                for q in range(3):
                    dF[3 * s + q, d] = (db[q] - u[q] * ub) / length
        best_k = 0
        best = np.inf
        for k in range(K):
            if not np.isfinite(const[l, k]):
                continue
            z2 = 0.0
            for i in range(FEATURE_ROWS):
                zi = 0.0
                for j in range(FEATURE_ROWS):
                    zi += L_inv[l, k, i, j] * (f[j] - means[l, k, j])
                z2 += zi * zi
            if z2 + const[l, k] < best:
                best = z2 + const[l, k]
                best_k = k
        cost += scale * scale * best
        for i in range(FEATURE_ROWS):
            zi = 0.0
            for j in range(FEATURE_ROWS):
                zi += L_inv[l, best_k, i, j] * (f[j] - means[l, best_k, j])
            e[FEATURE_ROWS * l + i] = -scale * zi
            for d in range(D):
                acc = 0.0
                for j in range(FEATURE_ROWS):
                    acc += L_inv[l, best_k, i, j] * dF[j, d]
                J[FEATURE_ROWS * l + i, d] = scale * acc
    return e, J, cost


def prior_residuals(skel: Skeleton, pp, R_local, n):
    """The rows at ``R_local`` (a Python entry for tests): (e (6L,), J (6L, n), cost)."""
    return prior_rows(skel.parent, skel.offset, skel.dof_joint, skel.dof_axis,
                      np.ascontiguousarray(R_local, dtype=float), int(n), *pp)
