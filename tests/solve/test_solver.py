"""Round trips solve(project(pose)) == pose, the solver's modes and its corner cases."""

import math

import numpy as np
import pytest

from puppetcam.model import pose_from_angles
from puppetcam.model.kinematics import Pose
from puppetcam.model.rotations import matrix_from_axis_angle
from puppetcam.model.views import Rig
from puppetcam.solve import SolverOptions, limit_violation_deg, solve
from puppetcam.synth.problems import make_problem, perturb

from solve_helpers import joint_error_pct, max_error_pct


@pytest.mark.parametrize("cameras", [2, 3, 4])
def test_cold_round_trip_over_seeded_problems(puppet, cameras):
    rng = np.random.default_rng(100 + cameras)
    errors = []
    for _ in range(40):
        pr = make_problem(puppet, rng, n_cameras=cameras, noise_px=0.5)
        result = solve(puppet, pr.points_px, pr.cameras)
        assert result, result.message
        assert result.rms_px < 1.0
        assert np.all(np.isfinite(result.pose.R_local))
        errors.append(joint_error_pct(puppet, result.pose, pr.pose))
    errors = np.array(errors)
    assert np.mean(errors < 1.0) >= 0.95, errors
    assert np.median(errors) < 0.4


def test_noise_free_solve_is_exact(puppet, rng):
    for _ in range(10):
        pr = make_problem(puppet, rng, n_cameras=2, noise_px=0.0)
        result = solve(puppet, pr.points_px, pr.cameras)
        assert result.rms_px < 1e-6
        assert joint_error_pct(puppet, result.pose, pr.pose) < 1e-5
        for got, want in zip(result.views, pr.views):
            np.testing.assert_allclose(got.R_cam_from_root, want.R_cam_from_root, atol=1e-7)
            np.testing.assert_allclose(got.t_cam_from_root, want.t_cam_from_root, atol=1e-8)


def test_warm_start_converges_in_few_iterations(puppet, rng):
    for _ in range(20):
        pr = make_problem(puppet, rng)
        start = perturb(puppet, pr, rng)
        result = solve(puppet, pr.points_px, pr.cameras, start=start, options=SolverOptions(cold_fallback=False))
        assert result and result.method == "warm"
        assert result.iterations <= 15
        assert joint_error_pct(puppet, result.pose, pr.pose) < 1.0


def test_result_reports_fit_and_uncertainty(puppet, rng):
    pr = make_problem(puppet, rng, noise_px=0.5)
    result = solve(puppet, pr.points_px, pr.cameras)
    C, M = pr.points_px.shape[:2]
    assert result.residuals_px.shape == (C, M)
    assert math.isclose(result.rms_px, float(np.sqrt(np.nanmean(result.residuals_px ** 2))), rel_tol=1e-9)
    assert result.iterations >= 1 and len(result.lambda_trace) >= 1
    assert result.converged and result.message.startswith("converged")
    assert np.all(np.isfinite(result.param_std)) and np.all(result.param_std > 0)
    moving = [i for i, j in enumerate(puppet.joints) if j.dof != "fixed"]
    assert np.all(result.joint_std_deg[moving] > 0)
    assert np.all(result.joint_std_deg[[i for i, j in enumerate(puppet.joints) if j.dof == "fixed"]] == 0)
    # more noise, more uncertainty
    noisy = make_problem(puppet, np.random.default_rng(7), noise_px=3.0, pose=pr.pose)
    quiet = make_problem(puppet, np.random.default_rng(7), noise_px=0.3, pose=pr.pose)
    assert solve(puppet, noisy.points_px, noisy.cameras).joint_std_deg.sum() > \
        solve(puppet, quiet.points_px, quiet.cameras).joint_std_deg.sum()


def test_position_uncertainty_ignores_a_straight_limbs_twist_and_grows_with_a_missing_marker(puppet):
    from puppetcam.synth.problems import look_at, pinhole, project_points

    h = puppet.height_m
    rest = pose_from_angles(puppet, np.zeros(puppet.n_internal))  # every limb straight
    views = [look_at([0.3 * h, 0.2 * h, 3 * h], [0, 0, 0]), look_at([-2.5 * h, 0.1 * h, 1.5 * h], [0, 0, 0])]
    cams = [pinhole(), pinhole()]
    px = project_points(puppet, rest, views, cams) + np.random.default_rng(0).normal(0, 0.5, (2, 15, 2))
    result = solve(puppet, px, cams)
    names = puppet.joint_names
    shoulder, elbow, wrist = (names.index(n) for n in ("l_shoulder", "l_elbow", "l_wrist"))
    # the straight arm's twist about itself moves nothing: its angle is poorly known, no position is
    assert result.joint_std_deg[shoulder] > 10.0
    assert result.joint_std_mm[shoulder] == 0.0  # the shoulder sits on the rigid torso
    assert 0.2 < result.joint_std_mm[elbow] < 5.0 and 0.2 < result.joint_std_mm[wrist] < 5.0
    rigid = [names.index(n) for n in ("pelvis", "chest", "head")]
    assert np.all(result.joint_std_mm[rigid] == 0.0)
    # without the wrist's marker the forearm's hinge is known only from its prior: bounded, and large
    missing = px.copy()
    missing[:, puppet.marker_names.index("l_wrist")] = np.nan
    blind = solve(puppet, missing, cams)
    sigma_elbow = math.degrees(puppet.joints[elbow].sigma[0])
    assert blind.joint_std_deg[elbow] == pytest.approx(sigma_elbow, rel=0.05)
    assert blind.joint_std_mm[wrist] > 10 * result.joint_std_mm[wrist]
    assert blind.joint_std_mm[wrist] < 1000 * h  # no more than the forearm could swing


def test_two_pi_correction(puppet, rng):
    pr = make_problem(puppet, rng, noise_px=0.0)
    knee = puppet.index("l_knee")
    # start with the knee a whole turn (and a bit) away from the truth: only the 2*pi correction brings it back
    R = np.array(pr.pose.R_local)
    hinge = np.array(pr.pose.hinge_angle)
    hinge[knee] += 2 * math.pi + 0.05
    R[knee] = matrix_from_axis_angle(puppet.joints[knee].axis, hinge[knee])
    result = solve(puppet, pr.points_px, pr.cameras, start=(Pose(R, hinge), pr.views),
                   options=SolverOptions(cold_fallback=False))
    lo, hi = puppet.joints[knee].limits[0]
    assert lo <= result.pose.hinge_angle[knee] <= hi
    assert abs(result.pose.hinge_angle[knee] - pr.pose.hinge_angle[knee]) < 1e-6


def test_elbow_canonicalisation(puppet, rng):
    """(upper-arm twist + pi, -elbow) gives the same joints; the solver returns the in-limits one."""
    pr = make_problem(puppet, rng, noise_px=0.0)
    elbow, shoulder = puppet.index("r_elbow"), puppet.index("r_shoulder")
    R = np.array(pr.pose.R_local)
    hinge = np.array(pr.pose.hinge_angle)
    bone = puppet.joints[elbow].offset_m / np.linalg.norm(puppet.joints[elbow].offset_m)
    R[shoulder] = R[shoulder] @ matrix_from_axis_angle(bone, math.pi)
    hinge[elbow] = -hinge[elbow]
    R[elbow] = matrix_from_axis_angle(puppet.joints[elbow].axis, hinge[elbow])
    mirrored = Pose(R, hinge)
    assert joint_error_pct(puppet, mirrored, pr.pose) < 1e-9  # identical joint positions
    assert limit_violation_deg(puppet, mirrored)[elbow] > 0
    result = solve(puppet, pr.points_px, pr.cameras, start=(mirrored, pr.views),
                   options=SolverOptions(cold_fallback=False))
    assert elbow in result.flipped_joints
    assert limit_violation_deg(puppet, result.pose)[elbow] == 0
    assert abs(result.pose.hinge_angle[elbow] - pr.pose.hinge_angle[elbow]) < 1e-6
    np.testing.assert_allclose(result.pose.R_local[shoulder], pr.pose.R_local[shoulder], atol=1e-6)


def test_missing_markers(puppet, rng):
    ok = 0
    for _ in range(20):
        pr = make_problem(puppet, rng, n_cameras=3)
        pts = pr.points_px.copy()
        # each camera loses a few markers, every marker stays seen by at least two cameras
        for c in range(3):
            for m in rng.choice(15, size=3, replace=False):
                if np.isfinite(pts[:, m, 0]).sum() > 2:
                    pts[c, m] = np.nan
        result = solve(puppet, pts, pr.cameras)
        np.testing.assert_array_equal(np.isfinite(result.residuals_px), np.isfinite(pts[..., 0]))
        assert result.ambiguous_markers == ()
        ok += bool(result) and joint_error_pct(puppet, result.pose, pr.pose) < 1.0
    assert ok >= 19


def test_marker_seen_by_one_camera_counts_and_is_flagged(puppet):
    pr = make_problem(puppet, np.random.default_rng(3), noise_px=0.0)
    pts = pr.points_px.copy()
    w = puppet.marker_names.index("l_wrist")
    pts[1, w] = np.nan
    result = solve(puppet, pts, pr.cameras)
    assert np.isfinite(result.residuals_px[0, w]) and np.isnan(result.residuals_px[1, w])
    assert result.ambiguous_markers == ("l_wrist",) and "l_wrist" in result.message
    # the wrist's ray pins the forearm to one of two mirror positions; both fit the image exactly and both
    # are offered, the more plausible first
    assert len(result.hypotheses) == 2 and result.hypotheses[0].pose is result.pose
    for h in result.hypotheses:
        assert h.rms_px < 1e-6
    assert min(max_error_pct(puppet, h.pose, pr.pose) for h in result.hypotheses) < 0.01
    assert max_error_pct(puppet, result.hypotheses[0].pose, result.hypotheses[1].pose) > 2.0


def test_locked_rig(puppet, rng):
    for _ in range(10):
        pr = make_problem(puppet, rng, n_cameras=3)
        R0, t0 = pr.views[0].R_cam_from_root, pr.views[0].t_cam_from_root
        rig = Rig(np.stack([v.R_cam_from_root @ R0.T for v in pr.views]),
                  np.stack([v.t_cam_from_root - v.R_cam_from_root @ R0.T @ t0 for v in pr.views]))
        result = solve(puppet, pr.points_px, pr.cameras, rig=rig)
        assert result, result.message
        assert joint_error_pct(puppet, result.pose, pr.pose) < 1.0
        assert result.root_in_rig is not None
        for c, view in enumerate(result.views):
            # every camera's view is the rig transform applied to the one root pose
            np.testing.assert_allclose(view.R_cam_from_root, rig.R_cam_from_rig[c] @ result.root_in_rig.R_cam_from_root,
                                       atol=1e-12)
        assert result.param_std.size == puppet.n_internal + 6


def test_robust_loss_survives_a_wrong_blob(puppet):
    rng = np.random.default_rng(11)
    plain_err, robust_err = [], []
    m = puppet.marker_names.index("r_wrist")
    for _ in range(10):
        pr = make_problem(puppet, rng, n_cameras=3)
        pts = pr.points_px.copy()
        pts[0, m] += [60.0, -45.0]  # a distractor blob taken for the wrist in camera 0
        start = perturb(puppet, pr, rng)
        robust = solve(puppet, pts, pr.cameras, start=start, options=SolverOptions(huber_px=2.0, max_rms_px=50))
        plain = solve(puppet, pts, pr.cameras, start=start, options=SolverOptions(max_rms_px=50))
        robust_err.append(joint_error_pct(puppet, robust.pose, pr.pose))
        plain_err.append(joint_error_pct(puppet, plain.pose, pr.pose))
        # the robust fit leaves the wrong blob standing out instead of bending the arm toward it
        assert np.unravel_index(np.nanargmax(robust.residuals_px), robust.residuals_px.shape) == (0, m)
    assert np.median(robust_err) < 0.5
    assert np.median(robust_err) < np.median(plain_err) / 3


def test_non_default_puppet_with_neck_spine_and_wrists(tmp_path, rng):
    from puppetcam.model import default_puppet_path, load_puppet

    src = default_puppet_path().read_text()
    # a spine bend between pelvis and chest, a 3-DOF neck and hinged hands
    src = src.replace('''[[joints]]
name = "chest"
parent = "pelvis"
offset_m = [0.0, 0.075, 0.012]
dof = "fixed"''', '''[[joints]]
name = "spine"
parent = "pelvis"
offset_m = [0.0, 0.035, 0.0]
dof = "hinge"
axis = [1.0, 0.0, 0.0]
limits_deg = [-30.0, 60.0]
sigma_deg = 20.0

[[joints]]
name = "chest"
parent = "spine"
offset_m = [0.0, 0.04, 0.012]
dof = "fixed"''')
    src = src.replace('''name = "head"
parent = "chest"
offset_m = [0.0, 0.045, -0.004]
dof = "fixed"''', '''name = "neck"
parent = "chest"
offset_m = [0.0, 0.01, -0.004]
dof = "ball"
euler = "ZXY"
limits_deg = [[-60.0, 60.0], [-60.0, 60.0], [-80.0, 80.0]]
sigma_deg = [30.0, 30.0, 30.0]
marker = false

[[joints]]
name = "head"
parent = "neck"
offset_m = [0.0, 0.035, 0.0]
dof = "fixed"''')
    for side in ("l", "r"):
        src = src.replace(f'''name = "{side}_wrist"
parent = "{side}_elbow"
offset_m = [0.0, -0.048, 0.0]
dof = "fixed"''', f'''name = "{side}_wrist"
parent = "{side}_elbow"
offset_m = [0.0, -0.048, 0.0]
dof = "hinge"
axis = [1.0, 0.0, 0.0]
limits_deg = [-70.0, 70.0]
sigma_deg = 30.0''')
        src += f'''
[[joints]]
name = "{side}_hand"
parent = "{side}_wrist"
offset_m = [0.0, -0.02, 0.0]
marker = true
colour_hex = "#123456"
'''
    path = tmp_path / "spine.toml"
    path.write_text(src)
    custom = load_puppet(path)
    assert custom.n_internal == 16 + 1 + 3 + 2
    ok = 0
    for _ in range(15):
        pr = make_problem(custom, rng, n_cameras=3)
        result = solve(custom, pr.points_px, pr.cameras)
        ok += bool(result) and joint_error_pct(custom, result.pose, pr.pose) < 1.0
    assert ok >= 13


def test_paper_method_runs_from_a_neutral_start(puppet, rng):
    pr = make_problem(puppet, rng)
    result = solve(puppet, pr.points_px, pr.cameras, start="neutral")
    assert result.method == "neutral" and result.iterations >= 1
    with pytest.raises(ValueError, match="start must be"):
        solve(puppet, pr.points_px, pr.cameras, start="sideways")


def test_angles_file_pose_is_recovered(puppet, rng, tmp_path):
    """A pose plus camera configuration read from a file, the way the paper's experiments were set up."""
    from puppetcam.synth.problems import load_problem, save_problem

    pr = make_problem(puppet, rng)
    save_problem(tmp_path / "p.json", puppet, pr)
    back = load_problem(tmp_path / "p.json", puppet)
    np.testing.assert_allclose(back.points_px, pr.points_px, equal_nan=True)
    np.testing.assert_allclose(back.pose.R_local, pr.pose.R_local, atol=1e-12)
    result = solve(puppet, back.points_px, back.cameras)
    assert joint_error_pct(puppet, result.pose, back.pose) < 1.0
    angles = np.zeros(puppet.n_internal)
    assert pose_from_angles(puppet, angles).R_local.shape == (len(puppet.joints), 3, 3)


def test_rig_estimated_from_free_view_solves_then_locked(puppet, rng):
    from puppetcam.solve import rig_from_solves
    from puppetcam.synth.problems import project_points, random_pose

    base = make_problem(puppet, rng, n_cameras=3)
    R0, t0 = base.views[0].R_cam_from_root, base.views[0].t_cam_from_root
    true_R = np.stack([v.R_cam_from_root @ R0.T for v in base.views])
    true_t = np.stack([v.t_cam_from_root - v.R_cam_from_root @ R0.T @ t0 for v in base.views])
    frames = []
    for _ in range(6):
        # the same cameras, the figure posed and moved anew each time
        pose = random_pose(puppet, rng)
        shift = rng.normal(0, 0.02, 3)
        views = [type(v)(v.R_cam_from_root, v.t_cam_from_root + v.R_cam_from_root @ shift) for v in base.views]
        pts = project_points(puppet, pose, views, base.cameras) + rng.normal(0, 0.5, (3, 15, 2))
        frames.append((pose, pts))
    rig = rig_from_solves([solve(puppet, pts, base.cameras) for _, pts in frames])
    for c in range(3):
        angle = np.degrees(np.arccos(np.clip((np.trace(rig.R_cam_from_rig[c] @ true_R[c].T) - 1) / 2, -1, 1)))
        assert angle < 0.5
        assert np.linalg.norm(rig.t_cam_from_rig[c] - true_t[c]) < 0.01  # cameras stand 0.6-0.9 m away
    pose, pts = frames[0]
    locked = solve(puppet, pts, base.cameras, rig=rig)
    assert locked and joint_error_pct(puppet, locked.pose, pose) < 1.0


def test_gimbal_configuration_is_no_special_case(puppet, rng):
    """Ball joints are stored as rotations, so an Euler middle angle of -90 degrees is an ordinary pose."""
    from puppetcam.model import angles_from_pose

    angles = angles_from_pose(puppet, make_problem(puppet, rng).pose)
    sk_cols = {j.name: k for k, j in zip(np.cumsum([0] + [j.n_dof for j in puppet.joints])[:-1], puppet.joints)}
    for name in ("l_shoulder", "r_shoulder", "l_hip"):
        angles[sk_cols[name] + 1] = -math.pi / 2  # the ZXY sequence's middle (x) angle: gimbal lock for Euler
    pose = pose_from_angles(puppet, angles)
    pr = make_problem(puppet, rng, noise_px=0.0, pose=pose)
    for start in (None, perturb(puppet, pr, rng)):
        result = solve(puppet, pr.points_px, pr.cameras, start=start)
        assert result.rms_px < 1e-6
        assert joint_error_pct(puppet, result.pose, pose) < 1e-5


def test_the_compiled_position_variance_matches_its_formula(puppet):
    from puppetcam.solve.fitter import joint_position_std, skeleton
    from puppetcam.solve.state import State

    rng = np.random.default_rng(1)
    skel = skeleton(puppet)
    pose = pose_from_angles(puppet, rng.normal(0, 0.5, puppet.n_internal))
    state = State(pose.R_local, pose.hinge_angle, np.eye(3)[None], np.zeros((1, 3)))
    A = rng.normal(size=(skel.n_internal, skel.n_internal))
    cov = A @ A.T * 1e-4
    R_world, origin = skel.forward(state.R_local)
    axes = np.einsum("dij,dj->di", R_world[skel.dof_joint], skel.dof_axis)
    lever = origin[:, None, :] - origin[skel.dof_joint][None, :, :]
    J = np.cross(axes[None], lever) * skel.descendant[skel.dof_joint].T[:, :, None]  # (N, D, 3)
    expected = np.sqrt(np.einsum("kdi,de,kei->k", J, cov, J))
    assert np.allclose(joint_position_std(skel, state, cov), expected, rtol=1e-12, atol=1e-15)
    assert np.all(np.isnan(joint_position_std(skel, state, np.full_like(cov, np.nan))))
