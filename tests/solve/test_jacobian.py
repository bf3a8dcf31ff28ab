"""The analytic Jacobian of the reprojection residuals against central finite differences."""

import numpy as np
import pytest

from puppetcam.model.views import Rig
from puppetcam.solve import build_problem
from puppetcam.solve.residuals import linearise
from puppetcam.solve.solver import skeleton
from puppetcam.solve.state import State, retract
from puppetcam.synth.problems import make_problem, perturb


def _numeric(skel, problem, state, n, h=1e-6, huber=None):
    cols = []
    for k in range(n):
        x = np.zeros(n)
        x[k] = h
        ep = linearise(skel, problem, retract(skel, state, x), huber_px=huber)[0]
        x[k] = -h
        em = linearise(skel, problem, retract(skel, state, x), huber_px=huber)[0]
        cols.append(-(ep - em) / (2 * h))  # e = measured - projected, J is d(projected)
    return np.stack(cols, axis=1)


@pytest.mark.parametrize("cameras", [1, 2, 3])
def test_free_view_jacobian(puppet, rng, cameras):
    skel = skeleton(puppet)
    pr = make_problem(puppet, rng, n_cameras=cameras)
    pose, views = perturb(puppet, pr, rng, joint_deg=20)
    problem = build_problem(puppet, pr.points_px, pr.cameras)
    state = State.from_pose(pose, np.stack([v.R_cam_from_root for v in views]),
                            np.stack([v.t_cam_from_root for v in views]))
    e, J, _, _ = linearise(skel, problem, state)
    np.testing.assert_allclose(J, _numeric(skel, problem, state, J.shape[1]), atol=1e-5 * np.abs(J).max())


def test_locked_rig_jacobian(puppet, rng):
    skel = skeleton(puppet)
    pr = make_problem(puppet, rng, n_cameras=3)
    # rig frame = camera 0; the unknown block is the root in the rig
    R0, t0 = pr.views[0].R_cam_from_root, pr.views[0].t_cam_from_root
    R_cr = np.stack([v.R_cam_from_root @ R0.T for v in pr.views])
    t_cr = np.stack([v.t_cam_from_root - v.R_cam_from_root @ R0.T @ t0 for v in pr.views])
    problem = build_problem(puppet, pr.points_px, pr.cameras, Rig(R_cr, t_cr))
    pose, _ = perturb(puppet, pr, rng, joint_deg=20)
    state = State.from_pose(pose, R0[None], t0[None] + 0.01)
    e, J, _, _ = linearise(skel, problem, state)
    assert J.shape[1] == puppet.n_internal + 6
    np.testing.assert_allclose(J, _numeric(skel, problem, state, J.shape[1]), atol=1e-5 * np.abs(J).max())


def test_huber_weighted_jacobian(puppet, rng):
    skel = skeleton(puppet)
    pr = make_problem(puppet, rng, n_cameras=2)
    pts = pr.points_px.copy()
    pts[0, 5] += 40.0  # an outlier beyond the Huber threshold
    problem = build_problem(puppet, pts, pr.cameras)
    state = State.from_pose(pr.pose, np.stack([v.R_cam_from_root for v in pr.views]),
                            np.stack([v.t_cam_from_root for v in pr.views]))
    e, J, _, raw = linearise(skel, problem, state, huber_px=2.0)
    assert np.linalg.norm(raw[5]) > 30 and np.linalg.norm(e[10:12]) < np.linalg.norm(raw[5])
    # IRLS rows are scaled by sqrt(w): the weighted Jacobian is the plain one times the same factors
    _, J_plain, _, _ = linearise(skel, problem, state)
    w = np.linalg.norm(e.reshape(-1, 2), axis=1) / np.maximum(np.linalg.norm(raw, axis=1), 1e-300)
    np.testing.assert_allclose(J, J_plain * np.repeat(w, 2)[:, None], atol=1e-9)


def test_kernel_skeleton_tuple_is_laid_out_by_name(puppet, rng):
    """The compiled kernels pick skeleton fields by the named indices of puppetcam.solve.kernel: the tuple
    kernel_args builds must hold each named field at its index (a field added in the middle once shifted them)."""
    from puppetcam.solve import kernel
    from puppetcam.solve.residuals import kernel_args

    skel = skeleton(puppet)
    pr = make_problem(puppet, rng, n_cameras=1)
    sk, _ = kernel_args(skel, build_problem(puppet, pr.points_px, pr.cameras))
    assert len(sk) == len(kernel.SK_FIELDS)
    for i, name in enumerate(kernel.SK_FIELDS):
        assert getattr(kernel, "SK_" + name.upper()) == i
        np.testing.assert_array_equal(sk[i], getattr(skel, name), err_msg=name)
    assert sk[kernel.SK_MARKER_OFFSET].flags.c_contiguous and sk[kernel.SK_MARKER_OFFSET].dtype == float
