"""The pose prior as LM rows: Jacobian against finite differences, off by default, and it helps a hidden limb end."""

import numpy as np
import pytest

import puppetcam
from puppetcam.bench.single import run_hidden_end
from puppetcam.model.pose_prior import default_pose_prior
from puppetcam.solve import SolverOptions
from puppetcam.solve.fitter import Fitter, skeleton
from puppetcam.solve.lm import levenberg_marquardt, no_prior_rows
from puppetcam.solve.prior_rows import prior_arrays, prior_residuals
from puppetcam.solve.solver import build_problem
from puppetcam.solve.state import State, n_params, retract
from puppetcam.synth import prior_clips
from puppetcam.synth.problems import make_problem, random_pose


@pytest.fixture(scope="module")
def puppet():
    return puppetcam.default_puppet()


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_jacobian_matches_finite_differences(puppet, seed):
    skel = skeleton(puppet)
    pose = random_pose(puppet, np.random.default_rng(seed), scale=0.7)
    pp = prior_arrays(skel, default_pose_prior(), 0.5)
    n = n_params(skel, 1)
    state = State(pose.R_local.copy(), pose.hinge_angle.copy(), np.eye(3)[None], np.array([[0.0, 0.0, 1.0]]))
    e, J, cost = prior_residuals(skel, pp, state.R_local, n)
    assert e.shape == (24,) and J.shape == (24, n)
    assert cost >= 0.25 * float(e @ e) - 1e-9  # the components' constants only add
    numeric = np.zeros_like(J)
    h = 1e-6
    for k in range(n):
        x = np.zeros(n)
        x[k] = h
        plus = prior_residuals(skel, pp, retract(skel, state, x).R_local, n)[0]
        x[k] = -h
        minus = prior_residuals(skel, pp, retract(skel, state, x).R_local, n)[0]
        numeric[:, k] = -(plus - minus) / (2 * h)  # rows are e = -s z: J = -de/dx
    assert np.abs(J).max() > 0.1
    np.testing.assert_allclose(J, numeric, atol=1e-6)
    assert np.all(J[:, skel.n_internal:] == 0)  # the view does not move the root-frame features


def test_off_by_default_and_exactly_the_image_fit(puppet):
    assert SolverOptions().pose_prior_weight_px == 0.0
    pr = make_problem(puppet, np.random.default_rng(5), n_cameras=1, noise_px=0.5)
    fitter = Fitter(puppet, build_problem(puppet, pr.points_px, pr.cameras), SolverOptions())
    assert fitter.prior_rows is None
    state = fitter.state(pr.pose, [v.R_cam_from_root for v in pr.views], [v.t_cam_from_root for v in pr.views])
    plain = levenberg_marquardt(fitter.skel, fitter.problem, state, fitter.w, fitter.settings)
    empty = levenberg_marquardt(fitter.skel, fitter.problem, state, fitter.w, fitter.settings,
                                pose_prior_rows=no_prior_rows(fitter.skel))
    assert plain.cost == empty.cost
    np.testing.assert_array_equal(plain.state.R_local, empty.state.R_local)
    np.testing.assert_array_equal(plain.jacobian, empty.jacobian)


def test_with_the_term_the_cost_is_image_plus_prior(puppet):
    pr = make_problem(puppet, np.random.default_rng(6), n_cameras=1, noise_px=0.5)
    fitter = Fitter(puppet, build_problem(puppet, pr.points_px, pr.cameras), SolverOptions(pose_prior_weight_px=0.5))
    assert fitter.prior_rows is not None
    state = fitter.state(pr.pose, [v.R_cam_from_root for v in pr.views], [v.t_cam_from_root for v in pr.views])
    out = fitter.fit(state)
    image = float(np.sum(out.residual_px ** 2))
    prior = prior_residuals(fitter.skel, fitter.prior_rows, out.state.R_local, out.jacobian.shape[1])[2]
    assert out.cost == pytest.approx(image + prior, rel=1e-9)
    assert out.jacobian.shape[0] == 2 * out.residual_px.shape[0] + 24
    result = fitter.result(out, method="test")
    assert result.rms_px == pytest.approx(np.sqrt(image / len(out.residual_px)))  # RMS stays the image's


def test_weight_is_validated():
    for bad in (-0.1, float("nan"), True, "1"):
        with pytest.raises(ValueError, match="pose_prior_weight_px"):
            SolverOptions(pose_prior_weight_px=bad)


def test_term_pulls_a_hidden_limb_end_toward_the_plausible_side(puppet):
    # held-out real poses (the clips bundled with the package), one camera, one wrist or ankle hidden
    frames = prior_clips.poses_of(prior_clips.held_out_motions(puppet))
    rng = np.random.default_rng(11)
    poses = [frames[i] for i in rng.choice(len(frames), 16, replace=False)]
    off = run_hidden_end(puppet, poses, 0.0, seed=12)
    on = run_hidden_end(puppet, poses, 0.25, seed=12)
    assert on["median_hidden_err_pct"] < off["median_hidden_err_pct"]
