"""Would another shot help: the advice names the limbs still open in depth and which side to turn the camera."""

import cv2
import numpy as np
import pytest

import puppetcam
from puppetcam.shots import MAX_IMAGE_BYTES, ShotSet, encode_frame, live_source, shot_advice, solve_shots
from puppetcam.shots.advice import view_azimuth_deg
from puppetcam.synth.shots import orbit_shots

PUPPET = puppetcam.default_puppet()


def advice_for(shot_set):
    out = solve_shots(PUPPET, shot_set)
    return shot_advice(PUPPET, shot_set.points_px, shot_set.cameras, out.result), out


@pytest.mark.parametrize("seed", range(4))
def test_one_shot_leaves_the_seen_limbs_open_and_says_which_way_to_turn(seed):
    synthetic = orbit_shots(PUPPET, np.random.default_rng(seed), n_shots=1)
    advice, _ = advice_for(synthetic.shot_set)
    assert advice.helps and advice.side in ("left", "right", "either") and advice.turn_deg == 45
    assert set(advice.limbs) <= {"left arm", "right arm", "left leg", "right leg"}
    assert "still ambiguous in depth" in advice.text and "turned ~45 degrees to" in advice.text


@pytest.mark.parametrize("seed", range(4))
def test_two_shots_45_degrees_apart_settle_every_limb(seed):
    synthetic = orbit_shots(PUPPET, np.random.default_rng(seed), n_shots=2, spacing_deg=45)
    advice, _ = advice_for(synthetic.shot_set)
    assert not advice.helps and advice.limbs == () and "settled" in advice.text


def test_the_same_place_twice_settles_nothing():
    """Two shots from one place measure nothing in depth: the baseline rule keeps the limbs open."""
    one = orbit_shots(PUPPET, np.random.default_rng(5), n_shots=1).shot_set
    advice, _ = advice_for(ShotSet(one.shots * 2))
    assert advice.helps


def test_only_the_limb_seen_once_is_ambiguous():
    synthetic = orbit_shots(PUPPET, np.random.default_rng(2), n_shots=2, spacing_deg=60)
    shots = synthetic.shot_set
    wrist = PUPPET.marker_names.index("l_wrist")
    elbow = PUPPET.marker_names.index("l_elbow")
    pts = shots[1].points_px.copy()
    pts[[wrist, elbow]] = np.nan  # the second shot does not see the left forearm and elbow
    shot_set = ShotSet((shots[0], shots[1].replace(points_px=pts)))
    advice, _ = advice_for(shot_set)
    assert advice.limbs == ("left arm",) and advice.side == "left" and "puppet's left" in advice.text


def test_azimuth_follows_the_orbit():
    synthetic = orbit_shots(PUPPET, np.random.default_rng(7), n_shots=2, spacing_deg=60)
    out = solve_shots(PUPPET, synthetic.shot_set)
    a, b = (view_azimuth_deg(PUPPET, out.result, s) for s in range(2))
    assert abs(((b - a + 180) % 360) - 180) == pytest.approx(60, abs=8)


def test_no_fit_no_advice_and_bad_points_named():
    shot_set = orbit_shots(PUPPET, np.random.default_rng(1), n_shots=1).shot_set
    assert shot_advice(PUPPET, shot_set.points_px, shot_set.cameras, None).text == "no joint fit yet"
    with pytest.raises(ValueError, match="points_px"):
        shot_advice(PUPPET, shot_set.points_px[0], shot_set.cameras, None)


def test_a_live_frame_is_kept_as_png_or_jpeg_under_the_bound():
    rng = np.random.default_rng(0)
    small = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    src = live_source(small)
    assert src.live and np.array_equal(cv2.imdecode(np.frombuffer(src.image, np.uint8), cv2.IMREAD_COLOR), small)
    noise = rng.integers(0, 255, (1080, 1920, 3), dtype=np.uint8)  # a PNG of noise is far over 2 MiB
    data = encode_frame(noise)
    assert len(data) <= MAX_IMAGE_BYTES and data[:3] == b"\xff\xd8\xff"
    with pytest.raises(ValueError, match="image must be"):
        encode_frame(np.zeros((4, 4), np.uint8))
