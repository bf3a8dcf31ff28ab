"""The bundle adjustment: its normal equations built for all frame-sets at once equal the sum of each frame-set's,
and its stop in noise units ends a crawl early, where the estimates lie well within their standard deviations of
the fully converged ones."""

import numpy as np
import pytest

from puppetcam.model import default_intrinsics, default_puppet, pose_from_angles
from puppetcam.selfcal import PuppetCalibrator
from puppetcam.selfcal.bundle import Bundle, BundleSettings, new_frame_state
from puppetcam.selfcal.layout import make_layout
from puppetcam.selfcal.refine import fixed_shared
from puppetcam.selfcal.residuals import Kinematics, frame_residuals
from puppetcam.selfcal.start import initial_frames
from puppetcam.synth.proportions import random_puppet
from puppetcam.synth.selfcal import selfcal_session

BASE = default_puppet()


def test_the_noise_stop_ends_a_crawl_within_a_fraction_of_a_standard_deviation():
    # seed 22: a session whose full fit crawls (100 iterations to the relative tolerance)
    s = selfcal_session(BASE, np.random.default_rng(22), frame_sets=20, cameras=2)
    cal = PuppetCalibrator(BASE, [default_intrinsics(c.width, c.height) for c in s.cameras])
    for p in s.points:
        cal.add(p)
    usable = [f for f, st in enumerate(cal._starts) if st is not None]
    start = cal._shared_start(usable)
    frames = [initial_frames(*cal._starts[f], start.R_rig, start.t_rig) for f in usable]
    full_settings = BundleSettings(noise_tolerance=None, tolerance=1e-12, max_iterations=400)
    full, _, full_out = cal._bundle(usable, full_settings).adjust(start, frames, start=start)
    noise, _, noise_out = cal._bundle(usable, BundleSettings()).adjust(start, frames, start=start)

    assert noise_out.message == "converged within the noise"
    assert noise_out.iterations < 0.6 * full_out.iterations, (noise_out.iterations, full_out.iterations)
    # the cost above the converged one is sigma^2 times the squared Mahalanobis distance: 0.1 sigma^2 at most
    assert 0 <= noise_out.cost - full_out.cost < 0.1 * full_out.sigma_px ** 2
    std = np.sqrt(np.diag(full_out.cov_shared))
    lay = cal.layout
    bones = np.abs(noise.lengths - full.lengths) / std[lay.slices["bones"]]
    focal_cols = [lay.slices["intrinsics"].start + lay.n_intrinsic_per_camera * c for c in range(2)]
    focal = np.abs(noise.focal - full.focal) / std[focal_cols]
    assert bones.max() < 0.3 and focal.max() < 0.3, (bones, focal)


def test_stacked_normal_equations_equal_the_sum_over_frame_sets():
    # frame-sets of 2 and 3 shots interleaved (two stacks), noise scales, markers missing, outliers in the Huber tail
    rng = np.random.default_rng(31)
    truth = random_puppet(BASE, rng)
    two = selfcal_session(BASE, rng, truth=truth, frame_sets=3, cameras=2, shots=2)
    three = selfcal_session(BASE, rng, truth=truth, frame_sets=2, cameras=2, shots=3, like=two)
    layout, shared = fixed_shared(truth, two.cameras, two.R_rig, two.t_rig)
    layout = make_layout(truth, 2, principal_point=True, k1=True)
    kin = Kinematics(layout)
    shared.k1[:] = [0.05, -0.1]
    order = [(two, 0), (three, 0), (two, 1), (two, 2), (three, 1)]
    points, states, scales = [], [], []
    for s, f in order:
        pose = pose_from_angles(truth, s.angles[f])
        states.append(new_frame_state(len(truth.joints), pose.R_local, pose.hinge_angle, s.R_root[f], s.t_root[f]))
        pts = s.points[f].copy()
        pts[rng.random(pts.shape[:3]) < 0.1] = np.nan
        pts[rng.random(pts.shape[:3]) < 0.1] += rng.normal(0, 8, 2)  # beyond the 3 px Huber threshold
        points.append(pts)
        scales.append(rng.uniform(1, 2.5, pts.shape[:3]))
    bundle = Bundle(kin, points, [(640, 480)] * 2, scales=scales)
    U, gp, blocks, cost, n_points, (raw, raw_px) = bundle.normal(shared, states, shared)
    assert bundle.cost(shared, states, shared) == pytest.approx(cost, rel=1e-12)

    extra, Je = bundle._extra(shared, shared)
    U_ref, gp_ref, cost_ref, n_ref, raw_ref = Je.T @ Je, Je.T @ extra, float(extra @ extra), 0, 0.0
    tail = 0
    h = bundle.settings.huber_px
    for f, (state, pts) in enumerate(zip(states, points)):
        r, Jl, Js, seen = frame_residuals(kin, shared, state, pts)
        sc = scales[f][seen][:, None]
        r, Jl, Js = r / sc, Jl / sc[:, :, None], Js / sc[:, :, None]
        norm = np.linalg.norm(r, axis=1)
        tail += int((norm > h).sum())
        w = np.sqrt(np.where(norm <= h, 1.0, h / norm))[:, None]
        cost_ref += float(np.where(norm <= h, norm ** 2, 2 * h * norm - h * h).sum())
        raw_ref += float(np.sum(r * r))
        n_ref += len(r)
        rw, Jl, Js = (r * w).reshape(-1), (Jl * w[:, :, None]).reshape(-1, Jl.shape[-1]), \
            (Js * w[:, :, None]).reshape(-1, layout.n_shared)
        U_ref += Js.T @ Js
        gp_ref += Js.T @ rw
        V, W, gl = blocks[f]
        assert V.shape == (kin.D + 6 * pts.shape[0],) * 2
        assert np.allclose(V, Jl.T @ Jl, rtol=1e-10, atol=1e-9 * np.abs(V).max())
        assert np.allclose(W, Js.T @ Jl, rtol=1e-10, atol=1e-9 * np.abs(W).max())
        assert np.allclose(gl, Jl.T @ rw, rtol=1e-10, atol=1e-9 * np.abs(gl).max())
    assert tail > 0  # the Huber weights are in play
    assert n_points == n_ref and raw == pytest.approx(raw_ref, rel=1e-12) and cost == pytest.approx(cost_ref, rel=1e-12)
    assert np.allclose(U, U_ref, rtol=1e-10, atol=1e-9 * np.abs(U).max())
    assert np.allclose(gp, gp_ref, rtol=1e-10, atol=1e-9 * np.abs(gp).max())
