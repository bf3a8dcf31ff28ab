"""Pixel noise per camera in the shots solve and the held-pose check: a blurrier camera's shots weigh less."""

import numpy as np
import pytest

import puppetcam
from puppetcam.model.kinematics import Skeleton
from puppetcam.shots import HeldPoseOptions, ShotSet, solve_shots
from puppetcam.shots.solve import weighted_shots
from puppetcam.solve import build_problem
from puppetcam.synth.shots import orbit_shots

PUPPET = puppetcam.default_puppet()
SKEL = Skeleton(PUPPET)


def _median_error_pct(result, pose):
    P = SKEL.marker_positions(result.pose.R_local)
    return np.median(np.linalg.norm(P - SKEL.marker_positions(pose.R_local), axis=1)) / PUPPET.height_m * 100.0


def _with_a_blurry_shot(seed, blur_px=3.0):
    """Three orbit shots at 0.3 px noise, the third from another camera ("blurry") with ``blur_px`` more."""
    rng = np.random.default_rng([seed, 9])
    s = orbit_shots(PUPPET, rng, n_shots=3, spacing_deg=45.0, noise_px=0.3)
    shots = list(s.shot_set)
    shots[2] = shots[2].replace(points_px=shots[2].points_px + rng.normal(0.0, blur_px, (len(PUPPET.marker_names), 2)),
                                camera_id="blurry")
    return s, ShotSet(tuple(shots))


def test_weighting_keeps_the_geometry():
    s, shots = _with_a_blurry_shot(0)
    weighted = weighted_shots(shots, np.array([1.0, 0.5, 0.1]))
    a = build_problem(PUPPET, shots.points_px, shots.cameras)
    b = build_problem(PUPPET, weighted.points_px, weighted.cameras)
    np.testing.assert_allclose(a.uv, b.uv, atol=1e-12, equal_nan=True)
    np.testing.assert_allclose(b.focal_px, a.focal_px * [1.0, 0.5, 0.1])


def test_a_blurrier_camera_weighs_less_and_raises_no_alarm():
    plain = HeldPoseOptions(noise_px=0.3)
    per_camera = HeldPoseOptions(noise_px=0.3, camera_noise_px={"blurry": 3.0})
    err_plain, err_weighted, alarms_plain, alarms_weighted = [], [], 0, 0
    for seed in range(10):
        s, shots = _with_a_blurry_shot(seed)
        a = solve_shots(PUPPET, shots, held=plain)
        b = solve_shots(PUPPET, shots, held=per_camera)
        assert a and b, (seed, a.message, b.message)
        err_plain.append(_median_error_pct(a.result, s.pose))
        err_weighted.append(_median_error_pct(b.result, s.pose))
        alarms_plain += bool(a.moved)
        alarms_weighted += bool(b.moved)
        # the figures handed out are in each camera's own pixels
        mean = np.nanmean(b.result.residuals_px, axis=1)
        assert mean[2] > 1.5 and mean[:2].max() < 0.6, mean
        np.testing.assert_allclose(b.held.shot_noise_px, [0.3, 0.3, 3.0])
        assert f"RMS {b.result.rms_px:.2f} px" in b.message
    assert np.median(err_weighted) < 0.5 * np.median(err_plain), (err_weighted, err_plain)
    assert alarms_plain >= 8 and alarms_weighted <= 2, (alarms_plain, alarms_weighted)


def test_a_move_seen_by_the_blurry_camera_is_still_caught():
    caught = 0
    for seed in range(8):
        rng = np.random.default_rng([seed, 10])
        s = orbit_shots(PUPPET, rng, n_shots=3, spacing_deg=45.0, noise_px=0.3, move_fraction=0.10)
        shots = list(s.shot_set)
        shots[2] = shots[2].replace(points_px=shots[2].points_px + rng.normal(0.0, 1.0, (15, 2)), camera_id="blurry")
        out = solve_shots(PUPPET, ShotSet(tuple(shots)),
                          held=HeldPoseOptions(noise_px=0.3, camera_noise_px={"blurry": 1.0}))
        caught += bool({j for m in out.moved for j in m.joints} & set(s.moved_markers))
    assert caught >= 6


@pytest.mark.parametrize("value, match", [({"cam1": 0.0}, r"camera_noise_px\['cam1'\] must be a positive"),
                                          ({"cam1": "1"}, "must be a positive number"),
                                          (5, "must map camera ids to pixel noise")])
def test_bad_camera_noise_is_named(value, match):
    with pytest.raises(ValueError, match=match):
        HeldPoseOptions(camera_noise_px=value)


def test_the_options_read_back_per_camera():
    o = HeldPoseOptions(noise_px=0.4, camera_noise_px={"b": 2, "a": 1.5})
    assert o.camera_noise_px == (("a", 1.5), ("b", 2.0)) and o.noise_for("b") == 2.0 and o.noise_for("c") == 0.4


def test_shots_command_takes_noise_per_camera(tmp_path, capsys):
    from puppetcam.cli import main

    args = ["shots", "shots", "--out", str(tmp_path / "k"), "--quiet"]
    assert main(args + ["--camera-noise", "cam0=0.8"]) == 0
    assert "pose1" in capsys.readouterr().out
    assert main(args + ["--camera-noise", "cam9=0.8"]) == 2
    assert "--camera-noise names camera 'cam9', not one of the folder's (cam0)" in capsys.readouterr().err
    assert main(args + ["--camera-noise", "cam0"]) == 2
    assert "--camera-noise must be ID=PX" in capsys.readouterr().err


def test_not_a_shot_set_is_named_before_any_weighting():
    with pytest.raises(ValueError, match="shot_set must be a ShotSet, got list"):
        solve_shots(PUPPET, [], held=HeldPoseOptions(camera_noise_px={"cam0": 2.0}))
    with pytest.raises(ValueError, match="held must be a HeldPoseOptions"):
        solve_shots(PUPPET, _with_a_blurry_shot(0)[1], held=0.5)
