"""Gaussian mixtures with full covariances: the log-density and a small seeded EM fit (numpy only).

A mixture of K components in D dimensions is three arrays: weights (K,), means (K, D), covariances (K, D, D).
The EM fit starts from k-means++ seeds, adds ``reg`` to every covariance's diagonal (so a component cannot
collapse onto a few points or onto the lower-dimensional manifold the data may lie on) and stops when the mean
log-likelihood gains less than ``tol`` per iteration.
"""

from __future__ import annotations

import math

import numpy as np


def _precision_cholesky(covariances):
    """Per component the upper-triangular U with U.T U = inverse covariance, and log det of the covariance."""
    L = np.linalg.cholesky(covariances)  # (K, D, D) lower
    eye = np.eye(covariances.shape[-1])
    L_inv = np.linalg.solve(L, np.broadcast_to(eye, covariances.shape))
    log_det = 2.0 * np.log(np.diagonal(L, axis1=1, axis2=2)).sum(axis=1)
    return L_inv, log_det


def component_log_density(X, means, covariances, *, factors=None):
    """log N(x; mean_k, cov_k) per point and component: ndarray, shape (n, K). X : (n, D).
    ``factors``: the (L_inv, log_det) of :func:`_precision_cholesky`, when the caller keeps them."""
    L_inv, log_det = _precision_cholesky(covariances) if factors is None else factors
    diff = X[:, None, :] - means[None, :, :]  # (n, K, D)
    z = np.einsum("kij,nkj->nki", L_inv, diff)
    D = X.shape[1]
    return -0.5 * (np.sum(z * z, axis=2) + log_det[None, :] + D * math.log(2.0 * math.pi))


def log_density(X, weights, means, covariances, *, factors=None):
    """log p(x) of the mixture per point: ndarray, shape (n,)."""
    a = component_log_density(X, means, covariances, factors=factors) + np.log(weights)[None, :]
    top = a.max(axis=1)
    return top + np.log(np.exp(a - top[:, None]).sum(axis=1))


def _kmeans_pp(X, k, rng):
    centres = [X[rng.integers(len(X))]]
    for _ in range(1, k):
        d2 = np.min([np.sum((X - c) ** 2, axis=1) for c in centres], axis=0)
        total = d2.sum()
        p = d2 / total if total > 0 else np.full(len(X), 1.0 / len(X))
        centres.append(X[rng.choice(len(X), p=p)])
    return np.array(centres)


def fit_gmm(X, k, rng, *, reg=1e-3, max_iterations=200, tol=1e-6):
    """Fit a K-component full-covariance mixture to the rows of X (n, D) by EM.

    rng : numpy Generator (the seeds of the k-means++ start). Returns (weights (K,), means (K, D),
    covariances (K, D, D), mean log-likelihood of X, iterations).
    """
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or len(X) < k or not np.all(np.isfinite(X)):
        raise ValueError(f"X must be a finite (n, D) array with n >= k = {k}, got shape {X.shape}")
    n, D = X.shape
    means = _kmeans_pp(X, k, rng)
    resp = np.zeros((n, k))
    resp[np.arange(n), np.argmin(((X[:, None, :] - means[None]) ** 2).sum(axis=2), axis=1)] = 1.0
    previous = -math.inf
    ll = -math.inf
    it = 0
    for it in range(1, max_iterations + 1):
        # M step
        nk = resp.sum(axis=0) + 1e-10
        weights = nk / n
        means = (resp.T @ X) / nk[:, None]
        diff = X[:, None, :] - means[None]
        covariances = np.einsum("nk,nki,nkj->kij", resp, diff, diff) / nk[:, None, None] + reg * np.eye(D)
        # E step
        a = component_log_density(X, means, covariances) + np.log(weights)[None, :]
        top = a.max(axis=1, keepdims=True)
        log_p = top[:, 0] + np.log(np.exp(a - top).sum(axis=1))
        resp = np.exp(a - log_p[:, None])
        ll = float(log_p.mean())
        if ll - previous < tol:
            break
        previous = ll
    return weights, means, covariances, ll, it
