"""Measuring the puppet and the cameras from the puppet itself, on synthetic truth (seeds apart from the bench's
1000+ and the development seeds 1 and 2)."""

import numpy as np
import pytest

from puppetcam.model import default_intrinsics, default_puppet, pose_from_angles
from puppetcam.model.rotations import compact_axis_angle_from_matrix
from puppetcam.selfcal import STAGES, PuppetCalibrator, SelfcalError, SelfcalOptions, calibrate_puppet
from puppetcam.selfcal.compare import canonical_geometry
from puppetcam.selfcal.layout import make_layout
from puppetcam.selfcal.residuals import Kinematics, frame_residuals
from puppetcam.selfcal.refine import fixed_shared
from puppetcam.synth.proportions import random_puppet
from puppetcam.synth.selfcal import held_poses, selfcal_session

BASE = default_puppet()
TORSO = ("pelvis", "chest", "head", "l_shoulder", "r_shoulder", "l_hip", "r_hip")


def guess(session):
    return [default_intrinsics(c.width, c.height) for c in session.cameras]


def errors(result, session, cameras=2):
    truth = session.truth
    layout = make_layout(BASE, cameras)
    L, m = canonical_geometry(layout, np.linalg.norm(truth.bone_offsets_m, axis=1),
                              np.array([j.marker_offset_m for j in truth.joints]))
    bones = [j for j in range(1, len(BASE.joints)) if layout.bone_of_joint[j] >= 0]
    bone = np.abs(result.bone_length_m[bones] - L[bones]) / truth.height_m * 100
    marker = {BASE.joints[i].name: float(np.linalg.norm(result.marker_offset_m[i] - m[i])) * 1000 * 0.3 /
              truth.height_m for i in BASE.marker_joints}
    focal = [abs(a.focal_px / b.focal_px - 1) * 100 for a, b in zip(result.cameras, session.cameras)]
    return bone, marker, focal


PROGRESS = []  # the two_camera fixture's progress reports


@pytest.fixture(scope="module")
def two_camera():
    s = selfcal_session(BASE, np.random.default_rng(21), frame_sets=20, cameras=2)
    return s, calibrate_puppet(BASE, s.points, guess(s), options=SelfcalOptions(height_m=s.truth.height_m),
                               progress=lambda *report: PROGRESS.append(report))


def test_progress_names_each_fit_and_counts_its_iterations(two_camera):
    solving = [r for r in PROGRESS if r[0] == "solving"]
    assert solving == [("solving", k, 20) for k in range(1, 21)] and PROGRESS[:20] == solving
    fits = []  # (stage, iterations) in the order run
    for stage, done, total in PROGRESS[20:]:
        assert stage.startswith("adjusting: ") and total == 0 and 1 <= done <= SelfcalOptions().max_iterations
        if done == 1:
            fits.append([stage, 0])
        assert fits and fits[-1][0] == stage and done == fits[-1][1] + 1  # counted from 1 within each fit
        fits[-1][1] = done
    names = [stage.removeprefix("adjusting: ") for stage, _ in fits]
    assert names[:2] == ["bones and cameras", "everything"]
    assert all(n in STAGES or n.startswith("mirror twin of ") for n in names), names
    assert any(n.startswith("mirror twin of l_") for n in names)  # the mannequin's hinges: elbows, knees


def test_two_cameras_recover_bones_focal_rig_and_torso_markers(two_camera):
    s, res = two_camera
    bone, marker, focal = errors(res, s)
    assert np.median(bone) < 0.5 and bone.max() < 1.5, bone
    assert max(focal) < 1.5, focal
    rig = np.degrees(np.linalg.norm(compact_axis_angle_from_matrix(res.R_rig[1].T @ s.R_rig[1])))
    assert rig < 0.3
    assert all(marker[n] < 1.5 for n in TORSO), marker
    assert res.rms_px < 1.0 and res.converged
    assert res.puppet.height_m == pytest.approx(s.truth.height_m)
    # the uncertainties are honest: each bone's error within four of its standard deviations (or 0.2 % H)
    layout = make_layout(BASE, 2)
    L, _ = canonical_geometry(layout, np.linalg.norm(s.truth.bone_offsets_m, axis=1),
                              np.array([j.marker_offset_m for j in s.truth.joints]))
    for j in range(1, len(BASE.joints)):
        assert abs(res.bone_length_m[j] - L[j]) < 4 * res.bone_std_m[j] + 0.002 * s.truth.height_m


def test_one_camera_three_shots_per_pose():
    s = selfcal_session(BASE, np.random.default_rng(22), frame_sets=20, cameras=1, shots=3)
    res = calibrate_puppet(BASE, s.points, guess(s), options=SelfcalOptions(height_m=s.truth.height_m))
    bone, marker, focal = errors(res, s, cameras=1)
    assert np.median(bone) < 0.5 and bone.max() < 2.0, bone
    assert focal[0] < 1.5


def test_scale_from_one_bone(two_camera):
    s, res = two_camera
    knee = BASE.index("l_knee")
    true_length = float(np.linalg.norm(s.truth.joints[knee].offset_m))
    cal = calibrate_puppet(BASE, s.points, guess(s), options=SelfcalOptions(bone=("l_knee", true_length)))
    assert cal.bone_length_m[knee] == pytest.approx(true_length, rel=1e-9)
    # the same shape as with the height: every bone in proportion
    ratio = cal.bone_length_m[1:] / res.bone_length_m[1:]
    assert np.allclose(ratio, ratio[0], rtol=1e-6)
    assert abs(cal.puppet.height_m / s.truth.height_m - 1) < 0.02
    # without a length the template's height is kept
    plain = calibrate_puppet(BASE, s.points, guess(s))
    assert plain.puppet.height_m == pytest.approx(BASE.height_m)


@pytest.mark.parametrize("symmetric", [True, False])
def test_symmetric_and_asymmetric_puppets(symmetric):
    rng = np.random.default_rng(23 + symmetric)
    truth = random_puppet(BASE, rng, symmetric=symmetric)
    s = selfcal_session(BASE, rng, truth=truth, frame_sets=20, cameras=2)
    res = calibrate_puppet(BASE, s.points, guess(s),
                           options=SelfcalOptions(height_m=truth.height_m, symmetric=symmetric))
    le, re_ = BASE.index("l_knee"), BASE.index("r_knee")
    if symmetric:
        assert res.bone_length_m[le] == res.bone_length_m[re_]
    else:
        true_diff = np.linalg.norm(truth.joints[le].offset_m) - np.linalg.norm(truth.joints[re_].offset_m)
        got = res.bone_length_m[le] - res.bone_length_m[re_]
        assert abs(got - true_diff) < 0.01 * truth.height_m
    bone, _, _ = errors(res, s)
    assert np.median(bone) < 0.5


def test_a_bone_that_never_bends_is_reported_with_advice():
    rng = np.random.default_rng(25)
    truth = random_puppet(BASE, rng)
    poses = held_poses(truth, rng, 16)
    col = 0
    for j in BASE.joints:  # the left elbow stays straight in every pose
        if j.name == "l_elbow":
            break
        col += j.n_dof
    for a in poses:
        a[col] = 0.0
    s = selfcal_session(BASE, rng, truth=truth, poses=poses, cameras=2)
    res = calibrate_puppet(BASE, s.points, guess(s), options=SelfcalOptions(height_m=truth.height_m))
    flagged = {e.name: e.advice for e in res.unconstrained}
    assert "bone l_elbow" in flagged and "bend the left elbow" in flagged["bone l_elbow"]
    le, re_ = BASE.index("l_elbow"), BASE.index("r_elbow")
    # the other arm bends; the weak marker prior bounds the straight arm's uncertainty (its elbow marker cannot be
    # far off the limb), without the prior only the images speak
    assert res.bone_std_m[le] > 4 * res.bone_std_m[re_]
    bare = calibrate_puppet(BASE, s.points, guess(s), options=SelfcalOptions(height_m=truth.height_m,
                                                                             marker_prior=None))
    assert bare.bone_std_m[le] > 20 * bare.bone_std_m[re_]
    assert "bone l_elbow" in {e.name for e in bare.unconstrained}
    assert "left elbow" in res.summary()


def test_incremental_estimates_shrink():
    s = selfcal_session(BASE, np.random.default_rng(26), frame_sets=24, cameras=2)
    cal = PuppetCalibrator(BASE, guess(s), SelfcalOptions(height_m=s.truth.height_m))
    for p in s.points[:8]:
        cal.add(p)
    first = cal.estimate()
    for p in s.points[8:]:
        cal.add(p)
    second = cal.estimate()
    assert second.n_pose_sets == 24 and first.n_pose_sets == 8
    assert np.median(second.bone_std_m[1:]) < 0.8 * np.median(first.bone_std_m[1:])


def test_frame_jacobian_matches_finite_differences():
    rng = np.random.default_rng(27)
    truth = random_puppet(BASE, rng)
    s = selfcal_session(BASE, rng, truth=truth, frame_sets=1, cameras=2, shots=2)
    layout, shared = fixed_shared(truth, s.cameras, s.R_rig, s.t_rig)
    layout = make_layout(truth, 2, principal_point=True, k1=True)
    kin = Kinematics(layout)
    shared.k1[:] = [0.05, -0.1]
    pose = pose_from_angles(truth, s.angles[0])
    from puppetcam.selfcal.bundle import Bundle, new_frame_state
    state = new_frame_state(len(truth.joints), pose.R_local, pose.hinge_angle, s.R_root[0], s.t_root[0])
    pts = np.nan_to_num(s.points[0], nan=300.0)  # every point in use
    r, Jl, Js, _ = frame_residuals(kin, shared, state, pts)
    bundle = Bundle(kin, [pts], [(640, 480)] * 2)
    eps = 1e-6
    for k in range(Jl.shape[-1]):
        d = np.zeros(Jl.shape[-1])
        d[k] = eps
        _, (st,) = bundle.apply(shared, [state], np.zeros(layout.n_shared), [d])
        r2, *_ = frame_residuals(kin, shared, st, pts, jacobian=False)
        assert np.allclose((r2 - r) / eps, Jl[..., k], atol=1e-3 * (1 + np.abs(Jl[..., k]).max()))
    for k in range(layout.n_shared):
        d = np.zeros(layout.n_shared)
        d[k] = eps
        sh, _ = bundle.apply(shared, [state], d, [np.zeros(Jl.shape[-1])])
        r2, *_ = frame_residuals(kin, sh, state, pts, jacobian=False)
        assert np.allclose((r2 - r) / eps, Js[..., k], atol=1e-3 * (1 + np.abs(Js[..., k]).max())), \
            layout.shared_names()[k]


# -- bad input: a clear message naming what is missing
def test_too_few_poses():
    s = selfcal_session(BASE, np.random.default_rng(28), frame_sets=3, cameras=2)
    with pytest.raises(SelfcalError, match="too few poses: 3"):
        calibrate_puppet(BASE, s.points, guess(s))


def test_one_pose_repeated():
    rng = np.random.default_rng(29)
    truth = random_puppet(BASE, rng)
    pose = held_poses(truth, rng, 1)[0]
    s = selfcal_session(BASE, rng, truth=truth, poses=[pose] * 12, cameras=2)
    with pytest.raises(SelfcalError, match="only 1 distinct pose"):
        calibrate_puppet(BASE, s.points, guess(s))


def test_markers_missing_in_most_frames():
    s = selfcal_session(BASE, np.random.default_rng(30), frame_sets=10, cameras=2)
    pts = [p.copy() for p in s.points]
    wrist = BASE.marker_names.index("l_wrist")
    for p in pts[:8]:
        p[:, :, wrist] = np.nan
    with pytest.raises(SelfcalError, match=r"missing in most frame-sets: l_wrist \(2 of 10\)"):
        calibrate_puppet(BASE, pts, guess(s))


@pytest.mark.parametrize("options, words", [
    (dict(bone=("l_tail", 0.05)), "has no joint 'l_tail'"),
    (dict(bone=("pelvis", 0.05)), "is the root"),
    (dict(bone=("l_elbow", 5.6)), "not a plausible length"),
    (dict(height_m=3.0), "not a plausible height"),
])
def test_bad_scale(options, words):
    with pytest.raises(SelfcalError, match=words):
        PuppetCalibrator(BASE, [default_intrinsics(640, 480)], SelfcalOptions(**options))


def test_negative_length():
    with pytest.raises(SelfcalError, match="positive"):
        SelfcalOptions(bone=("l_elbow", -0.05))


def test_held_frame_sets_finds_the_still_runs():
    from puppetcam.selfcal.sources import held_frame_sets

    rng = np.random.default_rng(31)
    a, b = rng.uniform(0, 600, (2, 1, 15, 2))
    moving = np.linspace(a, b, 6)[1:-1]
    seq = np.concatenate([np.repeat(a[None], 8, 0), moving, np.repeat(b[None], 3, 0), moving[::-1],
                          np.repeat(a[None], 6, 0)])
    seq = seq + rng.normal(0, 0.1, seq.shape)
    held = held_frame_sets(seq)
    assert len(held) == 2  # the 3-frame hold is too short
    assert np.allclose(held[0], a, atol=0.2) and np.allclose(held[1], a, atol=0.2)


def test_principal_point_and_k1_when_asked(two_camera):
    s, _ = two_camera
    res = calibrate_puppet(BASE, s.points, guess(s),
                           options=SelfcalOptions(height_m=s.truth.height_m, principal_point=True, k1=True))
    for got, true in zip(res.cameras, s.cameras):
        assert abs(got.dist[0]) < 0.05  # the truth has none
        assert np.hypot(*(got.K[:2, 2] - true.K[:2, 2])) < 15.0
        assert abs(got.focal_px / true.focal_px - 1) < 0.03
    assert any(e.name == "camera 0 focal length" for e in res.estimates)


def test_rendered_sessions_carry_the_detectors_points_and_miss_the_hidden_markers():
    """The rendered variant of a session (the bench's --rendered) keeps the truth and replaces the Gaussian points
    by detections in drawn images: close to the exact projections where a marker shows, missing where it is
    hidden or missed, and still measurable (seed apart from the bench's 2000+)."""
    from puppetcam.synth.selfcal import rendered_session

    s = selfcal_session(BASE, np.random.default_rng(35), frame_sets=12, cameras=2, noise_px=0.0)
    r = rendered_session(s, np.random.default_rng(135))
    assert r.truth is s.truth and r.angles is s.angles
    exact, found = np.stack(s.points), np.stack(r.points)
    assert found.shape == exact.shape
    seen = np.isfinite(found[..., 0])
    assert 0.6 < seen.mean() < 1.0  # some markers are behind the figure from some camera
    d = np.linalg.norm(found - exact, axis=-1)[seen]
    assert np.median(d) < 1.0 and np.percentile(d, 90) < 3.0
    result = calibrate_puppet(BASE, r.points, guess(r), options=SelfcalOptions(height_m=r.truth.height_m))
    bone, _, focal = errors(result, r)
    assert np.median(bone) < 1.0 and max(focal) < 5.0


def test_a_marker_on_the_back_is_refused_by_name_when_the_poses_never_show_it():
    """Seed 31's puppet wears its chest marker on its back (8 mm behind the joint); the cameras see the figure
    from the front in most poses, so in drawn images the marker is found in 4 of 12 frame-sets: the measurement
    refuses with the marker named, not a silent guess."""
    from puppetcam.synth.selfcal import rendered_session

    s = selfcal_session(BASE, np.random.default_rng(31), frame_sets=12, cameras=2, noise_px=0.0)
    r = rendered_session(s, np.random.default_rng(32))
    with pytest.raises(SelfcalError, match="chest"):
        calibrate_puppet(BASE, r.points, guess(r), options=SelfcalOptions(height_m=r.truth.height_m))


def test_a_frame_set_left_in_a_wrong_limb_configuration_is_solved_again_with_the_measurement():
    # the starts come from the template and the guessed cameras; a frame-set whose left arm stayed folded the
    # wrong way is found again by the pose solver once the puppet and the cameras are measured
    s = selfcal_session(BASE, np.random.default_rng(23), frame_sets=12, cameras=2)
    cal = PuppetCalibrator(BASE, guess(s), SelfcalOptions(height_m=s.truth.height_m))
    for p in s.points:
        cal.add(p)
    cal.estimate()
    usable = sorted(cal._frames)
    frames = [cal._frames[f].copy() for f in usable]
    kin, shared = cal.kin, cal._shared

    def rms(state, f):
        r, _, _, _ = frame_residuals(kin, shared, state, cal.points[f], jacobian=False)
        return float(np.sqrt(np.mean(np.sum(r * r, axis=1))))

    fitted = rms(frames[3], usable[3])
    elbow, shoulder = BASE.joint_names.index("l_elbow"), BASE.joint_names.index("l_shoulder")
    frames[3].hinge[elbow] += 1.2  # the forearm swung a long way: a misfit the bundle would bend to
    frames[3].R_local[shoulder] = frames[3].R_local[shoulder].T
    assert rms(frames[3], usable[3]) > 3 * fitted
    out, better = cal._second_look(shared, frames, usable)
    assert better >= 1
    assert rms(out[3], usable[3]) < 1.5 * fitted
    # frame-sets already fitted well are kept as good as they were
    assert all(rms(out[k], f) <= rms(frames[k], f) + 1e-9 for k, f in enumerate(usable))
    # nothing better to find: the frames are handed back as they were
    same, none = cal._second_look(shared, [cal._frames[f] for f in usable], usable)
    assert none == 0 and all(a is cal._frames[f] for a, f in zip(same, usable))
