"""Partly covered markers weighted by the noise the fit measures for them, the weak marker prior and the coarse first
stage (seeds apart from the bench's 2000+ and the development seeds 1-6)."""

import numpy as np
import pytest

from puppetcam.model import default_intrinsics, default_puppet
from puppetcam.selfcal import PuppetCalibrator, SelfcalError, SelfcalOptions, calibrate_puppet
from puppetcam.selfcal.weights import MIN_GROUP, noise_scales
from puppetcam.synth.selfcal import rendered_session, selfcal_session

from test_selfcal import errors, guess

BASE = default_puppet()


def residuals(rng, n, sigma):
    return rng.normal(0, sigma, (n, 2))


def test_each_coverage_group_gets_its_measured_noise():
    rng = np.random.default_rng(0)
    r = np.concatenate([residuals(rng, 400, 0.3), residuals(rng, 400, 1.2)])
    cov = np.r_[np.full(400, 0.98), np.full(400, 0.6)]
    scales = noise_scales(r, cov)
    assert np.allclose(scales[:400], 1.0)
    assert scales[400:] == pytest.approx(4.0, rel=0.15)


def test_a_group_too_small_to_measure_takes_the_next_better_ones_scale():
    rng = np.random.default_rng(1)
    few = MIN_GROUP // 3
    r = np.concatenate([residuals(rng, 300, 0.3), residuals(rng, 300, 0.9), residuals(rng, few, 5.0)])
    cov = np.r_[np.full(300, 1.0), np.full(300, 0.6), np.full(few, 0.2)]
    scales = noise_scales(r, cov)
    assert np.all(scales[600:] == scales[300])


def test_less_coverage_never_counts_as_better_and_unknown_coverage_counts_as_whole():
    rng = np.random.default_rng(2)
    r = np.concatenate([residuals(rng, 300, 0.3), residuals(rng, 300, 1.0), residuals(rng, 300, 0.5),
                        residuals(rng, 100, 0.3)])
    cov = np.r_[np.full(300, 1.0), np.full(300, 0.75), np.full(300, 0.3), np.full(100, np.nan)]
    scales = noise_scales(r, cov)
    assert scales[600] >= scales[300] > 2.5  # the 0.3 group's luck does not make it better than the 0.75 one
    assert np.all(scales[900:] == 1.0)


def test_too_few_points_anywhere_leave_every_point_alike():
    r = np.ones((MIN_GROUP - 1, 2))
    assert np.all(noise_scales(r, np.full(len(r), 0.6)) == 1.0)


def test_partly_covered_points_given_with_their_coverage_are_weighted_down():
    s = selfcal_session(BASE, np.random.default_rng(23), frame_sets=20, cameras=2)
    rng = np.random.default_rng(24)
    covered = [rng.random(p.shape[:3]) < 0.3 for p in s.points]  # 30 % of the detections partly covered, 3 px off
    points = [np.where(c[..., None], p + rng.normal(0, 3.0, p.shape), p) for p, c in zip(s.points, covered)]
    coverage = [np.where(c, 0.6, 1.0) for c in covered]
    options = SelfcalOptions(height_m=s.truth.height_m)
    plain = errors(calibrate_puppet(BASE, points, guess(s), options=options), s)
    weighted = errors(calibrate_puppet(BASE, points, guess(s), options=options, coverage=coverage), s)
    rms = [float(np.sqrt(np.mean(np.square(e)))) for e in (plain[0], weighted[0])]
    print("bone RMS % of the height, plain / weighted:", rms, "focal %:", max(plain[2]), max(weighted[2]))
    assert rms[1] < 0.75 * rms[0]
    assert np.median(list(weighted[1].values())) < np.median(list(plain[1].values()))
    assert np.median(weighted[0]) <= 0.5 and weighted[0].max() <= 1.0 and max(weighted[2]) <= 1.0


def test_markers_missing_in_some_views_do_not_trap_a_bone_at_a_wrong_length():
    # seed 45: detected in drawn images, some markers hidden from a camera: freed together from the start, a
    # forearm's marker offsets and the arm's bones settled 2.3 % of the height off (rig 0.34 deg); coarse to fine
    # they do not
    s = selfcal_session(BASE, np.random.default_rng(45), frame_sets=20, cameras=2)
    s = rendered_session(s, np.random.default_rng([45, 9]))
    assert np.isnan(np.stack(s.points)).any()
    result = calibrate_puppet(BASE, s.points, guess(s), options=SelfcalOptions(height_m=s.truth.height_m),
                              coverage=s.coverage)
    bone, marker, focal = errors(result, s)
    assert np.median(bone) <= 0.5 and bone.max() <= 1.0
    assert max(focal) <= 1.0


def test_bad_coverage_and_marker_prior_are_refused():
    s = selfcal_session(BASE, np.random.default_rng(25), frame_sets=5, cameras=2)
    cal = PuppetCalibrator(BASE, [default_intrinsics(640, 480)] * 2)
    with pytest.raises(SelfcalError, match="coverage must have shape"):
        cal.add(s.points[0], np.ones((2, 3)))
    with pytest.raises(SelfcalError, match="marker_prior"):
        SelfcalOptions(marker_prior=0.0)
    with pytest.raises(SelfcalError, match="coverage for 1 frame-sets, points for 5"):
        calibrate_puppet(BASE, s.points, guess(s), coverage=[None])
