"""Compiled analytic limb angles for the cold start (see :func:`puppetcam.solve.init.pose_from_points`)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .kernel import _exp_so3


@njit(cache=True, nogil=True)
def _normalised(v):
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return v / max(n, 1e-300), n


@njit(cache=True, nogil=True)
def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@njit(cache=True, nogil=True)
def _frame(a, b):
    """Orthonormal frame (columns) with first axis a and second axis b made perpendicular to a."""
    b = b - (b @ a) * a
    b, _ = _normalised(b)
    F = np.empty((3, 3))
    F[:, 0] = a
    F[:, 1] = b
    F[:, 2] = _cross(a, b)
    return F


# A jitted copy of puppetcam.model.rotations.matrix_from_two_vectors, for the compiled cold start.
@njit(cache=True, nogil=True)
def _rotation_between(a, b):
    """Smallest rotation taking unit a onto unit b."""
    v = _cross(a, b)
    s = math.sqrt(v @ v)
    c = a @ b
    out = np.empty((3, 3))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        k = 0 if abs(a[0]) <= min(abs(a[1]), abs(a[2])) else (1 if abs(a[1]) <= abs(a[2]) else 2)
        e = np.zeros(3)
        e[k] = 1.0
        perp, _ = _normalised(_cross(a, e))
        _exp_so3(perp[0] * math.pi, perp[1] * math.pi, perp[2] * math.pi, out)
        return out
    ang = math.atan2(s, c) / s
    _exp_so3(v[0] * ang, v[1] * ang, v[2] * ang, out)
    return out


@njit(cache=True, nogil=True)
def pose_from_points(parent, offset, dof_code, axis, child_ptr, child_idx, target, known, min_bend_sin):
    """Joint rotations from joint positions (root frame), tree order. dof_code: 0 fixed, 1 hinge, 2 ball.

    Returns R_local (N, 3, 3), hinge (N,). Joints whose children's positions are unknown stay at rest.
    """
    n = parent.shape[0]
    R_local = np.zeros((n, 3, 3))
    hinge = np.zeros(n)
    R_world = np.zeros((n, 3, 3))
    origin = np.zeros((n, 3))
    for i in range(n):
        R_local[i] = np.eye(3)
    for i in range(n):
        if i > 0:
            p = parent[i]
            for a in range(3):
                origin[i, a] = origin[p, a] + R_world[p, a] @ offset[i]
            R_rest = R_world[p].copy()
        else:
            R_rest = np.eye(3)
        code = dof_code[i]
        if code == 2:
            n_seen = 0
            first = -1
            for q in range(child_ptr[i], child_ptr[i + 1]):
                c = child_idx[q]
                if known[c] and math.sqrt(offset[c] @ offset[c]) > 1e-9:
                    n_seen += 1
                    if first < 0:
                        first = c
            if n_seen >= 2:
                H = np.zeros((3, 3))  # Kabsch: sum of observed (rest frame) x model offsets
                for q in range(child_ptr[i], child_ptr[i + 1]):
                    c = child_idx[q]
                    if known[c] and math.sqrt(offset[c] @ offset[c]) > 1e-9:
                        obs = R_rest.T @ (target[c] - origin[i])
                        H += np.outer(obs, offset[c])
                U, _, Vt = np.linalg.svd(H)
                S = np.eye(3)
                if np.linalg.det(U @ Vt) < 0:
                    S[2, 2] = -1.0
                R_local[i] = U @ S @ Vt
            elif n_seen == 1:
                c = first
                r1, _ = _normalised(offset[c].copy())
                d1, _ = _normalised(R_rest.T @ (target[c] - origin[i]))
                R = _rotation_between(r1, d1)
                if dof_code[c] == 1:
                    for q in range(child_ptr[c], child_ptr[c + 1]):
                        g = child_idx[q]
                        if known[g]:
                            d2, _ = _normalised(R_rest.T @ (target[g] - target[c]))
                            nrm, s = _normalised(_cross(d1, d2))
                            if s > min_bend_sin:
                                # twist so that the hinge axis lies along the limb plane's normal
                                R = _frame(d1, nrm) @ _frame(r1, axis[c].copy()).T
                            break
                R_local[i] = R
        elif code == 1:
            for q in range(child_ptr[i], child_ptr[i + 1]):
                c = child_idx[q]
                if known[c]:
                    ax = axis[i]
                    r = offset[c] - (offset[c] @ ax) * ax
                    d = R_rest.T @ (target[c] - origin[i])
                    d = d - (d @ ax) * ax
                    th = math.atan2(ax @ _cross(r, d), r @ d)
                    hinge[i] = th
                    _exp_so3(ax[0] * th, ax[1] * th, ax[2] * th, R_local[i])
                    break
        R_world[i] = R_rest @ R_local[i]
    return R_local, hinge


@njit(cache=True, nogil=True)
def triangulate(uv, observed, R, t):
    """Least-squares ray intersection for K hypotheses at once; see :func:`puppetcam.solve.init.triangulate`.

    uv (C, M, 2), observed (C, M), R (K, C, 3, 3), t (K, C, 3) -> points (K, M, 3), rms (K, M), NaN where a
    marker has fewer than two rays or near-parallel ones.
    """
    K, C = R.shape[0], R.shape[1]
    M = uv.shape[1]
    points = np.full((K, M, 3), np.nan)
    rms = np.full((K, M), np.nan)
    d = np.empty(3)
    for k in range(K):
        centre = np.empty((C, 3))
        for c in range(C):
            for a in range(3):
                centre[c, a] = -(R[k, c, 0, a] * t[k, c, 0] + R[k, c, 1, a] * t[k, c, 1] + R[k, c, 2, a] * t[k, c, 2])
        for m in range(M):
            A = np.zeros((3, 3))
            b = np.zeros(3)
            n = 0
            for c in range(C):
                if not observed[c, m]:
                    continue
                n += 1
                u, v = uv[c, m, 0], uv[c, m, 1]
                for a in range(3):  # ray direction in the root frame: R^T (u, v, 1)
                    d[a] = R[k, c, 0, a] * u + R[k, c, 1, a] * v + R[k, c, 2, a]
                dn = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
                for a in range(3):
                    d[a] /= dn
                for i in range(3):
                    for j in range(3):
                        p = (1.0 if i == j else 0.0) - d[i] * d[j]
                        A[i, j] += p
                        b[i] += p * centre[c, j]
            if n < 2:
                continue
            det = (A[0, 0] * (A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]) - A[0, 1] * (A[1, 0] * A[2, 2] - A[1, 2] * A[2, 0])
                   + A[0, 2] * (A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]))
            if det <= 1e-8:
                continue
            X = np.linalg.solve(A, b)
            err = 0.0
            for c in range(C):
                if not observed[c, m]:
                    continue
                xc = R[k, c] @ X + t[k, c]
                if xc[2] <= 0:
                    err += 1e6
                else:
                    err += (xc[0] / xc[2] - uv[c, m, 0]) ** 2 + (xc[1] / xc[2] - uv[c, m, 1]) ** 2
            points[k, m] = X
            rms[k, m] = math.sqrt(err / n)
    return points, rms


@njit(cache=True, nogil=True)
def _reproject_rms(R, t, points, uv, observed):
    """RMS reprojection error (normalised units) of points (P, 3) through one camera; inf if any observed point
    lies behind it."""
    err = 0.0
    n = 0
    for p in range(points.shape[0]):
        if not observed[p]:
            continue
        x = R[0, 0] * points[p, 0] + R[0, 1] * points[p, 1] + R[0, 2] * points[p, 2] + t[0]
        y = R[1, 0] * points[p, 0] + R[1, 1] * points[p, 1] + R[1, 2] * points[p, 2] + t[1]
        z = R[2, 0] * points[p, 0] + R[2, 1] * points[p, 1] + R[2, 2] * points[p, 2] + t[2]
        if z <= 0.0:
            return math.inf, n
        err += (x / z - uv[p, 0]) ** 2 + (y / z - uv[p, 1]) ** 2
        n += 1
    return err, n


@njit(cache=True, nogil=True)
def mirror_twin(points, uv, R, t, normal):
    """The PnP pose and its mirror twin (see :func:`puppetcam.solve.init.view_candidates`) with their RMS.

    points (P, 3), uv (P, 2), R (3, 3), t (3,), normal (3,) -> Rs (2, 3, 3), ts (2, 3), rms (2,), inf = behind.
    """
    P = points.shape[0]
    centroid = np.zeros(3)
    for p in range(P):
        centroid += points[p]
    centroid /= P
    c_cam = R @ centroid + t
    v = c_cam / math.sqrt(c_cam @ c_cam)
    Hv = np.eye(3) - 2.0 * np.outer(v, v)
    Hn = np.eye(3) - 2.0 * np.outer(normal, normal)
    Rs = np.empty((2, 3, 3))
    ts = np.empty((2, 3))
    Rs[0] = R
    ts[0] = t
    Rs[1] = Hv @ R @ Hn
    ts[1] = c_cam - Rs[1] @ centroid
    rms = np.empty(2)
    seen = np.ones(P, dtype=np.bool_)
    for k in range(2):
        err, n = _reproject_rms(Rs[k], ts[k], points, uv, seen)
        rms[k] = math.sqrt(err / max(n, 1))
    return Rs, ts, rms


@njit(cache=True, nogil=True)
def score_views(R, t, points, uv, observed):
    """Torso reprojection RMS of each hypothesis: R (K, C, 3, 3), t (K, C, 3), points (P, 3) in the root
    frame, uv (C, P, 2), observed (C, P) -> (K,), inf where a point falls behind a camera."""
    K, C = R.shape[0], R.shape[1]
    out = np.empty(K)
    for k in range(K):
        total = 0.0
        count = 0
        for c in range(C):
            err, n = _reproject_rms(R[k, c], t[k, c], points, uv[c], observed[c])
            total += err
            count += n
        out[k] = math.sqrt(total / max(count, 1)) if math.isfinite(total) else math.inf
    return out
