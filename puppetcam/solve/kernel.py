"""Compiled inner loops of the solver: forward kinematics, residuals with their Jacobian, and the retraction.

These run once or twice per LM iteration; written as plain loops over joints and markers and compiled with
numba, they take microseconds where the same work as small NumPy array operations takes a tenth of a
millisecond (the call overhead of ~40 tiny array operations). The maths is documented in
:mod:`puppetcam.solve.residuals` and :mod:`puppetcam.solve.state`; tests check this code against
finite differences.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..model.kinematics import _matmul3, _matvec3, forward

MIN_DEPTH = 1e-6  # a marker at or behind the camera makes a candidate state invalid

# The skeleton tuple ``sk`` the kernels take (puppetcam.solve.residuals.kernel_args builds it in this order): its
# fields by name, so that a kernel picking a few of them cannot silently pick the wrong ones when the layout grows.
# numba reads these module constants at compile time, as literal indices.
SK_FIELDS = ("parent", "offset", "marker_joints", "marker_offset", "dof_joint", "dof_axis", "pair_marker", "pair_dof",
             "ball_joints", "ball_cols", "hinge_joints", "hinge_cols", "hinge_axes", "hinge_limits")
(SK_PARENT, SK_OFFSET, SK_MARKER_JOINTS, SK_MARKER_OFFSET, SK_DOF_JOINT, SK_DOF_AXIS, SK_PAIR_MARKER, SK_PAIR_DOF,
 SK_BALL_JOINTS, SK_BALL_COLS, SK_HINGE_JOINTS, SK_HINGE_COLS, SK_HINGE_AXES, SK_HINGE_LIMITS) = range(len(SK_FIELDS))
SK_RESIDUAL_FIELDS = SK_BALL_JOINTS  # sk[:SK_RESIDUAL_FIELDS]: what the residuals need; the rest: the retraction's


# A jitted copy of puppetcam.model.rotations.matrix_from_compact_axis_angle, written into ``out``: compiled code
# cannot call the numpy one, and the LM loop runs it for every ball joint at every step.
@njit(cache=True, nogil=True)
def _exp_so3(x, y, z, out):
    theta2 = x * x + y * y + z * z
    if theta2 < 1e-12:
        s = 1.0 - theta2 / 6.0
        c = 0.5 - theta2 / 24.0
    else:
        theta = math.sqrt(theta2)
        s = math.sin(theta) / theta
        c = (1.0 - math.cos(theta)) / theta2
    out[0, 0] = 1.0 - c * (y * y + z * z)
    out[0, 1] = -s * z + c * x * y
    out[0, 2] = s * y + c * x * z
    out[1, 0] = s * z + c * x * y
    out[1, 1] = 1.0 - c * (x * x + z * z)
    out[1, 2] = -s * x + c * y * z
    out[2, 0] = -s * y + c * x * z
    out[2, 1] = s * x + c * y * z
    out[2, 2] = 1.0 - c * (x * x + y * y)


@njit(cache=True, nogil=True)
def linearise(parent, offset, marker_joints, marker_offset, dof_joint, dof_axis, pair_marker, pair_dof,
              R_local, R_block, t_block, cam_block, R_c0, t_c0,
              obs_camera, obs_marker, obs_uv, obs_focal, n_blocks, want_jacobian):
    """Pixel residuals (m, 2) of the observed markers and, if asked, the Jacobian (m, 2, n) of the projection.

    marker_offset (M, 3): each marker's centre in its joint's frame (all zero: the joint centres).
    Returns (res, J, valid); valid is False when an observed marker lies at or behind its camera.
    """
    R_world, origin = forward(parent, offset, R_local)
    M = marker_joints.shape[0]
    D = dof_joint.shape[0]
    n = D + 6 * n_blocks
    C = cam_block.shape[0]
    m = obs_camera.shape[0]
    P = np.empty((M, 3))
    for k in range(M):
        j = marker_joints[k]
        P[k] = origin[j]
        # marker = origin + R_world @ offset; skipped for a centred marker, so those stay bit for bit as before
        if marker_offset[k, 0] != 0.0 or marker_offset[k, 1] != 0.0 or marker_offset[k, 2] != 0.0:
            for a in range(3):
                P[k, a] += R_world[j, a, 0] * marker_offset[k, 0] + R_world[j, a, 1] * marker_offset[k, 1] \
                    + R_world[j, a, 2] * marker_offset[k, 2]
    # tree Jacobian of marker positions: dp/dtheta = a x (p - o) for the (marker, DOF) pairs that move
    dP = np.zeros((M, D, 3))
    ax = np.empty(3)
    X = np.empty(3)
    Q = np.empty(3)
    if want_jacobian:
        for q in range(pair_marker.shape[0]):
            mk, d = pair_marker[q], pair_dof[q]
            jt = dof_joint[d]
            _matvec3(R_world[jt], dof_axis[d], ax)
            lx = P[mk, 0] - origin[jt, 0]
            ly = P[mk, 1] - origin[jt, 1]
            lz = P[mk, 2] - origin[jt, 2]
            dP[mk, d, 0] = ax[1] * lz - ax[2] * ly
            dP[mk, d, 1] = ax[2] * lx - ax[0] * lz
            dP[mk, d, 2] = ax[0] * ly - ax[1] * lx
    # camera-from-root of each camera
    R_cam = np.empty((C, 3, 3))
    t_cam = np.empty((C, 3))
    for c in range(C):
        b = cam_block[c]
        _matmul3(R_c0[c], R_block[b], R_cam[c])
        _matvec3(R_c0[c], t_block[b], t_cam[c])
        for a in range(3):
            t_cam[c, a] += t_c0[c, a]
    res = np.empty((m, 2))
    J = np.zeros((m, 2, n)) if want_jacobian else np.zeros((0, 2, n))
    Jp = np.empty((2, 3))
    A = np.empty((2, 3))
    B = np.empty((2, 3))
    for r in range(m):
        c = obs_camera[r]
        mk = obs_marker[r]
        _matvec3(R_cam[c], P[mk], X)
        for a in range(3):
            X[a] += t_cam[c, a]
        if X[2] < MIN_DEPTH:
            return res, J, False
        iz = 1.0 / X[2]
        u = X[0] * iz
        v = X[1] * iz
        f = obs_focal[r]
        res[r, 0] = (obs_uv[r, 0] - u) * f
        res[r, 1] = (obs_uv[r, 1] - v) * f
        if not want_jacobian:
            continue
        fz = f * iz
        Jp[0, 0] = fz
        Jp[0, 1] = 0.0
        Jp[0, 2] = -u * fz
        Jp[1, 0] = 0.0
        Jp[1, 1] = fz
        Jp[1, 2] = -v * fz
        _matmul_23(Jp, R_cam[c], A)
        for d in range(D):
            for k in range(2):
                J[r, k, d] = A[k, 0] * dP[mk, d, 0] + A[k, 1] * dP[mk, d, 1] + A[k, 2] * dP[mk, d, 2]
        # pose block: rotation about the figure's root (d/domega of R q is -[R q]x) and translation
        _matmul_23(Jp, R_c0[c], B)
        b = cam_block[c]
        _matvec3(R_block[b], P[mk], Q)
        col = D + 6 * b
        for k in range(2):
            J[r, k, col + 0] = Q[1] * B[k, 2] - Q[2] * B[k, 1]
            J[r, k, col + 1] = Q[2] * B[k, 0] - Q[0] * B[k, 2]
            J[r, k, col + 2] = Q[0] * B[k, 1] - Q[1] * B[k, 0]
            J[r, k, col + 3] = B[k, 0]
            J[r, k, col + 4] = B[k, 1]
            J[r, k, col + 5] = B[k, 2]
    return res, J, True


@njit(cache=True, nogil=True)
def linearise_robust(sk, pb, R_local, R_block, t_block, huber):
    """IRLS-weighted (e (2m,), J (2m, n)), the robust (Huber; plain squares when huber <= 0) cost and the raw
    residuals (m, 2); cost is inf for an invalid state. sk, pb: see puppetcam.solve.residuals.kernel_args."""
    parent, offset, marker_joints, marker_offset, dof_joint, dof_axis, pair_marker, pair_dof = sk[:SK_RESIDUAL_FIELDS]
    (cam_block, R_c0, t_c0, obs_camera, obs_marker, obs_uv, obs_focal, n_blocks) = pb
    res, J, valid = linearise(parent, offset, marker_joints, marker_offset, dof_joint, dof_axis, pair_marker, pair_dof,
                          R_local, R_block, t_block, cam_block, R_c0, t_c0, obs_camera, obs_marker,
                          obs_uv, obs_focal, n_blocks, True)
    m = res.shape[0]
    n = J.shape[2]
    if not valid:
        return np.zeros(2 * m), np.zeros((2 * m, n)), np.inf, res
    cost = 0.0
    e = np.empty(2 * m)
    Jf = J.reshape(2 * m, n).copy()
    for r in range(m):
        r2 = res[r, 0] ** 2 + res[r, 1] ** 2
        w = 1.0
        if huber > 0.0:
            rn = math.sqrt(r2)
            if rn > huber:
                cost += 2.0 * huber * rn - huber * huber
                w = math.sqrt(huber / rn)
            else:
                cost += r2
        else:
            cost += r2
        e[2 * r] = res[r, 0] * w
        e[2 * r + 1] = res[r, 1] * w
        if w != 1.0:
            for c in range(n):
                Jf[2 * r, c] *= w
                Jf[2 * r + 1, c] *= w
    return e, Jf, cost, res



@njit(cache=True, nogil=True)
def _matmul_23(A, B, out):
    for i in range(2):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@njit(cache=True, nogil=True)
def retract(ball_joint, ball_col, hinge_joint, hinge_col, hinge_axis, R_local, hinge, R_block, t_block, x):
    """Apply the correction x in place to copies of the state arrays; see :func:`puppetcam.solve.state.retract`."""
    R_local = R_local.copy()
    hinge = hinge.copy()
    R_block = R_block.copy()
    t_block = t_block.copy()
    E = np.empty((3, 3))
    T = np.empty((3, 3))
    for k in range(ball_joint.shape[0]):
        i, d = ball_joint[k], ball_col[k]
        _exp_so3(x[d], x[d + 1], x[d + 2], E)
        _matmul3(R_local[i], E, T)
        R_local[i] = T
    for k in range(hinge_joint.shape[0]):
        i, d = hinge_joint[k], hinge_col[k]
        hinge[i] += x[d]
        a = hinge_axis[k]
        th = hinge[i]
        _exp_so3(a[0] * th, a[1] * th, a[2] * th, R_local[i])
    base = x.shape[0] - 6 * R_block.shape[0]
    for b in range(R_block.shape[0]):
        k = base + 6 * b
        _exp_so3(x[k], x[k + 1], x[k + 2], E)
        _matmul3(E, R_block[b], T)
        R_block[b] = T
        for a in range(3):
            t_block[b, a] += x[k + 3 + a]
    return R_local, hinge, R_block, t_block


@njit(cache=True, nogil=True)
def _normal_cholesky(J, e, damping):
    """Lower Cholesky factor L of J^T J + diag(damping) (in place in the returned array) and g = J^T e."""
    m, n = J.shape
    A = np.zeros((n, n))
    g = np.zeros(n)
    for r in range(m):
        er = e[r]
        for i in range(n):
            Ji = J[r, i]
            if Ji == 0.0:
                continue
            g[i] += Ji * er
            for j in range(i + 1):
                A[i, j] += Ji * J[r, j]
    for i in range(n):
        A[i, i] += damping[i]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if s <= 0.0:
            return A, g, False
        d = math.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    return A, g, True


@njit(cache=True, nogil=True)
def damped_step(J, e, damping):
    """Solve (J^T J + diag(damping)) x = J^T e by Cholesky; returns (x, ok). ok is False if not positive definite."""
    A, g, ok = _normal_cholesky(J, e, damping)
    if not ok:
        return g, False
    n = g.shape[0]
    x = g.copy()
    for i in range(n):  # forward: L y = g
        s = x[i]
        for k in range(i):
            s -= A[i, k] * x[k]
        x[i] = s / A[i, i]
    for i in range(n - 1, -1, -1):  # back: L^T x = y
        s = x[i]
        for k in range(i + 1, n):
            s -= A[k, i] * x[k]
        x[i] = s / A[i, i]
    return x, True


@njit(cache=True, nogil=True)
def inverse_parts(J, damping, k):
    """Of A^-1, A = J^T J + diag(damping): the diagonal (n,) and the leading k x k block (the internal DOFs'
    covariance, up to the residual variance); NaN when A is not positive definite."""
    n = J.shape[1]
    L, _, ok = _normal_cholesky(J, np.zeros(J.shape[0]), damping)
    diag = np.full(n, np.nan)
    block = np.full((k, k), np.nan)
    if not ok:
        return diag, block
    # column i of L^-1 solves L y = e_i; (A^-1)_ab = sum_i (L^-1)_ia (L^-1)_ib
    Linv = np.zeros((n, n))
    for i in range(n):
        Linv[i, i] = 1.0 / L[i, i]
        for r in range(i + 1, n):
            s = 0.0
            for q in range(i, r):
                s -= L[r, q] * Linv[q, i]
            Linv[r, i] = s / L[r, r]
    for j in range(n):
        s = 0.0
        for i in range(j, n):  # L^-1 is lower triangular
            s += Linv[i, j] * Linv[i, j]
        diag[j] = s
    for a in range(k):
        for b in range(a, k):
            s = 0.0
            for i in range(b, n):
                s += Linv[i, a] * Linv[i, b]
            block[a, b] = s
            block[b, a] = s
    return diag, block


@njit(cache=True, nogil=True)
def joint_position_variance(R_world, origin, dof_joint, dof_axis, descendant, C):
    """Per joint, the variance (m^2, summed over x, y, z) of its root-frame position under the internal DOFs'
    covariance ``C`` (D, D): J_k C J_k^T traced, with J_k[:, d] = a_d x (p_k - o_d) for the DOFs above joint k."""
    N, D = origin.shape[0], dof_joint.shape[0]
    axes = np.zeros((D, 3))
    for d in range(D):
        R = R_world[dof_joint[d]]
        for i in range(3):
            axes[d, i] = R[i, 0] * dof_axis[d, 0] + R[i, 1] * dof_axis[d, 1] + R[i, 2] * dof_axis[d, 2]
    out = np.zeros(N)
    Jk = np.zeros((D, 3))
    for k in range(N):
        for d in range(D):
            j = dof_joint[d]
            if descendant[j, k]:
                lx = origin[k, 0] - origin[j, 0]
                ly = origin[k, 1] - origin[j, 1]
                lz = origin[k, 2] - origin[j, 2]
                Jk[d, 0] = axes[d, 1] * lz - axes[d, 2] * ly
                Jk[d, 1] = axes[d, 2] * lx - axes[d, 0] * lz
                Jk[d, 2] = axes[d, 0] * ly - axes[d, 1] * lx
            else:
                Jk[d, 0] = Jk[d, 1] = Jk[d, 2] = 0.0
        s = 0.0
        for a in range(D):
            if Jk[a, 0] == 0.0 and Jk[a, 1] == 0.0 and Jk[a, 2] == 0.0:
                continue
            for b in range(D):
                s += C[a, b] * (Jk[a, 0] * Jk[b, 0] + Jk[a, 1] * Jk[b, 1] + Jk[a, 2] * Jk[b, 2])
        out[k] = s
    return out
