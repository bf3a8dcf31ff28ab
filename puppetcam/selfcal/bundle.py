"""Levenberg-Marquardt over every frame-set at once, with the Schur complement on the shared unknowns.

Given the shared unknowns, each frame-set's pose and root placements are independent, so the normal matrix is an
arrow: a small dense block per frame-set (16 + 6 per shot columns for the mannequin), a dense shared block (about
70 columns) and their couplings. Each step eliminates the frame-set blocks (``S = U - sum W V^-1 W^T``), solves
the shared step, then each frame-set's step: the cost is linear in the number of frame-sets. The residuals and
Jacobians of all frame-sets with one shot count are computed as one stack of arrays (``stacked_residuals``).

Gauge: images fix the puppet's shape, not its size (every length, marker offset and translation scaled together
projects the same), so a stiff residual holds the sum of the bone lengths at its start value while fitting; the
caller rescales afterwards to the length the user gave. The principal point and k1, when estimated, have weak
priors at the start values so that a set of poses that does not fix them leaves them there.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ..model.rotations import matrix_from_compact_axis_angle
from .residuals import FrameState, Kinematics, Shared, stacked_residuals

log = logging.getLogger(__name__)

GAUGE_WEIGHT = 1e4  # residual per relative change of the summed bone length: stiff next to pixels
PP_SIGMA_FRACTION = 0.05  # of the image width
K1_SIGMA = 0.3


@dataclass(frozen=True)
class BundleSettings:
    """max_iterations; tolerance : stop when a step lowers the cost by less than this fraction; noise_tolerance,
    noise_window : stop when the last ``noise_window`` steps together lowered the cost by less than
    ``noise_tolerance`` times the residual variance (None: never); huber_px : robust loss threshold per marker
    (None: least squares); lambda0 : the starting damping."""

    max_iterations: int = 100
    tolerance: float = 1e-6
    # In a curved valley (a marker offset trading with a bone length) LM crawls: dozens of steps each lowering the
    # cost by a hundredth of the residual variance. Near a minimum the cost above it is sigma^2 times the squared
    # Mahalanobis distance of the unknowns from it, so steps that together lower it by 0.1 sigma^2 moved the
    # unknowns by about a third of a standard deviation (jointly): less than the estimate's own noise.
    noise_tolerance: float | None = 0.1
    noise_window: int = 5
    huber_px: float | None = 3.0
    lambda0: float = 1e-3


@dataclass
class BundleOutcome:
    """What :func:`adjust` ends with. cov_shared : covariance of the shared step (n_shared, n_shared) at the
    solution, scaled by the residual variance; sigma_px : that scale (RMS per coordinate); rms_px : per marker."""

    iterations: int
    converged: bool
    cost: float
    rms_px: float
    sigma_px: float
    n_points: int
    cov_shared: np.ndarray
    message: str


class Bundle:
    """The problem: the layout's kinematics, the measured points per frame-set and the gauge's start value."""

    def __init__(self, kin: Kinematics, points, image_sizes, *, settings=None, scales=None, marker_prior=None):
        self.kin = kin
        # (mean (M, 3), sigma metres): a weak prior on every marker offset, or None
        self.marker_prior = marker_prior
        self.layout = kin.layout
        self.points = [np.asarray(p, dtype=float) for p in points]
        # per frame-set (S, C, M): each point's noise over the best points' (1: as good; None: all alike)
        self.scales = None if scales is None else [np.asarray(s, dtype=float) for s in scales]
        self.image_sizes = np.asarray(image_sizes, dtype=float).reshape(-1, 2)
        self.settings = settings or BundleSettings()
        self._group_cache = None
        self._bone_counts = np.array([len(j) for j in self.layout.bone_joints], dtype=float)
        self._prior_jacobian = self._prior_rows_jacobian()

    # -- priors and gauge: extra residual rows on the shared block only
    def _extra(self, shared: Shared, start: Shared, *, jacobian=True):
        """(residuals, their Jacobian (rows, n_shared) or None without ``jacobian``): the gauge's row, then the
        marker prior's, then per camera the principal point's and k1's priors."""
        lay = self.layout
        counts = self._bone_counts
        total0 = float(counts @ start.lengths)
        rows = [GAUGE_WEIGHT * (float(counts @ shared.lengths) - total0) / total0]
        if self.marker_prior is not None:
            mean, sigma = self.marker_prior
            for m, basis in enumerate(lay.marker_basis):
                rows.extend(basis.T @ (shared.marker_offset[m] - mean[m]) / sigma)
        for c in range(lay.n_cameras):
            if lay.principal_point:
                sigma = PP_SIGMA_FRACTION * self.image_sizes[c, 0]
                rows.extend((shared.pp[c, k] - start.pp[c, k]) / sigma for k in range(2))
            if lay.k1:
                rows.append((shared.k1[c] - start.k1[c]) / K1_SIGMA)
        if not jacobian:
            return np.array(rows), None
        gauge = np.zeros(lay.n_shared)
        gauge[lay.slices["bones"]] = GAUGE_WEIGHT * counts / total0
        return np.array(rows), np.vstack([gauge, self._prior_jacobian])

    def _prior_rows_jacobian(self):
        """The Jacobian of the prior rows of :meth:`_extra` (after the gauge's): constant, built once."""
        lay = self.layout
        n = lay.n_shared
        J = []
        if self.marker_prior is not None:
            _, sigma = self.marker_prior
            for basis, cols in zip(lay.marker_basis, lay.marker_cols):
                for d in basis.T @ basis / sigma:
                    row = np.zeros(n)
                    row[cols] = d
                    J.append(row)
        ni = lay.n_intrinsic_per_camera
        for c in range(lay.n_cameras):
            col = lay.slices["intrinsics"].start + ni * c + 1
            if lay.principal_point:
                sigma = PP_SIGMA_FRACTION * self.image_sizes[c, 0]
                for k in range(2):
                    row = np.zeros(n)
                    row[col + k] = 1.0 / sigma
                    J.append(row)
                col += 2
            if lay.k1:
                row = np.zeros(n)
                row[col] = 1.0 / K1_SIGMA
                J.append(row)
        return np.array(J).reshape(-1, n)

    def _weights(self, r):
        """Huber weights per point (IRLS), r (n, 2)."""
        h = self.settings.huber_px
        if h is None:
            return np.ones(len(r))
        norm = np.linalg.norm(r, axis=1)
        return np.where(norm <= h, 1.0, h / np.maximum(norm, 1e-12))

    def _groups(self):
        """The frame-sets by shot count, each group stacked for :func:`stacked_residuals`: (indices, points
        (F, S, C, M, 2), noise scales (F, S, C, M), ones without scales). Built once."""
        if self._group_cache is None:
            by_shots = {}
            for f, pts in enumerate(self.points):
                by_shots.setdefault(pts.shape[0], []).append(f)
            self._group_cache = []
            for fs in by_shots.values():
                pts = np.stack([self.points[f] for f in fs])
                scale = np.ones(pts.shape[:-1]) if self.scales is None else np.stack([self.scales[f] for f in fs])
                self._group_cache.append((fs, pts, scale))
        return self._group_cache

    def cost(self, shared, frames, start):
        total = 0.0
        for fs, pts, scale in self._groups():
            r, _, _, seen = stacked_residuals(self.kin, shared, [frames[f] for f in fs], pts, jacobian=False)
            total += self._robust((r / scale[..., None])[seen])
        extra, _ = self._extra(shared, start, jacobian=False)
        return total + float(extra @ extra)

    def _robust(self, r):
        h = self.settings.huber_px
        sq = np.sum(r * r, axis=1)
        if h is None:
            return float(sq.sum())
        norm = np.sqrt(sq)
        return float(np.where(norm <= h, sq, 2 * h * norm - h * h).sum())

    def normal(self, shared, frames, start):
        """The arrow-shaped normal equations: (U, g_shared, blocks, cost, n_points, (raw_sq, raw_sq_px)) with blocks
        a list of (V, W, g_local) per frame-set; raw_sq in noise units (the scales), raw_sq_px in pixels."""
        n = self.layout.n_shared
        U = np.zeros((n, n))
        gp = np.zeros(n)
        blocks = [None] * len(frames)
        cost, n_points, raw, raw_px = 0.0, 0, 0.0, 0.0
        for fs, pts, scale in self._groups():
            r, Jl, Js, seen = stacked_residuals(self.kin, shared, [frames[f] for f in fs], pts)
            raw_px += float(np.sum(r * r))
            rs = (r / scale[..., None])[seen]  # the seen residuals in noise units
            cost += self._robust(rs)
            raw += float(np.sum(rs * rs))
            n_points += len(rs)
            a = np.zeros(seen.shape)  # per point: the robust weight's root over its noise scale; 0 where unseen
            a[seen] = np.sqrt(self._weights(rs)) / scale[seen]
            F = len(fs)
            rw = (r * a[..., None]).reshape(F, -1)
            Jl = (Jl * a[..., None, None]).reshape(F, -1, Jl.shape[-1])
            Js = (Js * a[..., None, None]).reshape(F, -1, n)
            U += Js.reshape(-1, n).T @ Js.reshape(-1, n)
            gp += Js.reshape(-1, n).T @ rw.reshape(-1)
            JlT = Jl.transpose(0, 2, 1)
            V, W, gl = JlT @ Jl, Js.transpose(0, 2, 1) @ Jl, (JlT @ rw[..., None])[..., 0]
            for k, f in enumerate(fs):
                blocks[f] = (V[k], W[k], gl[k])
        extra, Je = self._extra(shared, start)
        U += Je.T @ Je
        gp += Je.T @ extra
        cost += float(extra @ extra)
        return U, gp, blocks, cost, n_points, (raw, raw_px)

    def step(self, U, gp, blocks, lam, *, fix_shared=False):
        """The damped step (shared, per frame-set local) from the normal equations."""
        n = U.shape[0]
        if fix_shared:
            dl = []
            for V, W, gl in blocks:
                k = V.shape[0]
                Vd = V + lam * np.diag(np.diag(V) + 1e-9 * np.trace(V) / k + 1e-12)
                dl.append(_inv_spd(Vd) @ -gl)
            return np.zeros(n), dl
        Ud = U + lam * np.diag(np.diag(U) + 1e-9 * np.trace(U) / n + 1e-12)
        S = Ud.copy()
        b = -gp.copy()
        solved = []
        for V, W, gl in blocks:
            k = V.shape[0]
            Vd = V + lam * np.diag(np.diag(V) + 1e-9 * np.trace(V) / k + 1e-12)
            Vinv = _inv_spd(Vd)
            WV = W @ Vinv
            S -= WV @ W.T
            b += WV @ gl
            solved.append((Vinv, W, gl))
        dp = _solve_spd(S, b)
        dl = [Vinv @ (-gl - W.T @ dp) for Vinv, W, gl in solved]
        return dp, dl

    def apply(self, shared: Shared, frames, dp, dl):
        lay = self.layout
        s = shared.copy()
        s.lengths += dp[lay.slices["bones"]]
        for m, cols in enumerate(lay.marker_cols):
            s.marker_offset[m] += lay.marker_basis[m] @ dp[cols]
        ni = lay.n_intrinsic_per_camera
        for c in range(lay.n_cameras):
            col = lay.slices["intrinsics"].start + ni * c
            s.focal[c] += dp[col]
            col += 1
            if lay.principal_point:
                s.pp[c] += dp[col:col + 2]
                col += 2
            if lay.k1:
                s.k1[c] += dp[col]
            if c > 0:
                col = lay.slices["rig"].start + 6 * (c - 1)
                s.R_rig[c] = matrix_from_compact_axis_angle(dp[col:col + 3]) @ s.R_rig[c]
                s.t_rig[c] += dp[col + 3:col + 6]
        out = []
        D = self.kin.D
        for state, d in zip(frames, dl):
            st = state.copy()
            self.kin.apply_pose_step(st, d[:D])
            for k in range(st.R_root.shape[0]):
                st.R_root[k] = matrix_from_compact_axis_angle(d[D + 6 * k:D + 6 * k + 3]) @ st.R_root[k]
                st.t_root[k] += d[D + 6 * k + 3:D + 6 * k + 6]
            out.append(st)
        return s, out

    def covariance(self, U, blocks, sigma2):
        """Covariance of the shared unknowns: sigma2 times the inverse of the Schur-reduced normal matrix.
        Directions the poses do not constrain come out with huge variances (a tiny ridge keeps it finite)."""
        S = U.copy()
        for V, W, _ in blocks:
            k = V.shape[0]
            Vinv = _inv_spd(V + np.eye(k) * (1e-10 * np.trace(V) / k + 1e-14))
            S -= W @ Vinv @ W.T
        n = S.shape[0]
        S = 0.5 * (S + S.T) + np.eye(n) * (1e-12 * np.trace(S) / n)
        w, Q = np.linalg.eigh(S)
        w = np.maximum(w, 1e-18 * max(w.max(), 1e-300))
        return sigma2 * (Q / w) @ Q.T

    def _dof(self, n_points, blocks):
        return max(2 * n_points - self.layout.n_shared - sum(b[0].shape[0] for b in blocks), 1)

    def adjust(self, shared: Shared, frames, *, start: Shared | None = None, progress=None, fix_shared=False,
               abandon=None):
        """Run LM from ``shared`` and ``frames``; returns (shared, frames, BundleOutcome).
        progress : called as ``progress(iteration, cost)`` after every iteration; fix_shared : keep the shared
        unknowns (the puppet and cameras are known: only the poses move); abandon : called as ``abandon(shared)``
        after every step taken, True stops there (a trial start not worth finishing: the outcome's message is
        "abandoned", with no covariance)."""
        start = start or shared.copy()
        settings = self.settings
        lam = settings.lambda0
        U, gp, blocks, cost, n_points, raw = self.normal(shared, frames, start)
        converged, it, message = False, 0, "iteration limit reached"
        recent = [cost]  # the cost after each of the last accepted steps
        for it in range(1, settings.max_iterations + 1):
            improved = False
            for _ in range(12):
                try:
                    dp, dl = self.step(U, gp, blocks, lam, fix_shared=fix_shared)
                except np.linalg.LinAlgError:
                    lam *= 10.0
                    continue
                new_shared, new_frames = self.apply(shared, frames, dp, dl)
                new_cost = self.cost(new_shared, new_frames, start)
                if np.isfinite(new_cost) and new_cost < cost:
                    improved = True
                    break
                lam *= 4.0
            if progress is not None:
                progress(it, cost)
            if not improved:
                converged, message = True, "no further decrease"
                break
            decrease = (cost - new_cost) / max(cost, 1e-300)
            shared, frames = new_shared, new_frames
            if abandon is not None and abandon(shared):  # no covariance: the caller drops this fit
                return shared, frames, BundleOutcome(iterations=it, converged=False, cost=new_cost, rms_px=math.nan,
                                                     sigma_px=math.nan, n_points=n_points, cov_shared=None,
                                                     message="abandoned")
            lam = max(lam / 3.0, 1e-12)
            U, gp, blocks, cost, n_points, raw = self.normal(shared, frames, start)
            if decrease < settings.tolerance:
                converged, message = True, "converged"
                break
            recent = (recent + [cost])[-(settings.noise_window + 1):]
            if (settings.noise_tolerance is not None and len(recent) > settings.noise_window
                    and recent[0] - cost < settings.noise_tolerance * raw[0] / self._dof(n_points, blocks)):
                converged, message = True, "converged within the noise"
                break
        sigma2 = raw[0] / self._dof(n_points, blocks)  # in noise units: the covariance is the weighted problem's
        cov = self.covariance(U, blocks, sigma2)
        outcome = BundleOutcome(iterations=it, converged=converged, cost=cost,
                                rms_px=math.sqrt(raw[1] / max(n_points, 1)), sigma_px=math.sqrt(sigma2),
                                n_points=n_points, cov_shared=cov, message=message)
        return shared, frames, outcome


def _inv_spd(A):
    try:
        L = np.linalg.cholesky(A)
        Li = np.linalg.inv(L)
        return Li.T @ Li
    except np.linalg.LinAlgError:
        return np.linalg.pinv(A)


def _solve_spd(A, b):
    try:
        L = np.linalg.cholesky(A)
        y = np.linalg.solve(L, b)
        return np.linalg.solve(L.T, y)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(A, b, rcond=None)[0]


def new_frame_state(n_joints, R_local, hinge, R_root, t_root):
    return FrameState(np.array(R_local, dtype=float), np.array(hinge, dtype=float),
                      np.array(R_root, dtype=float).reshape(-1, 3, 3), np.array(t_root, dtype=float).reshape(-1, 3))
