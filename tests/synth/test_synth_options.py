"""`puppetcam synth` refuses options out of bounds, and a session that would render too many images, in one line
before it renders anything."""

import pytest
from synth_helpers import TINY_BVH

from puppetcam.cli import main
from puppetcam.cli.synth import MAX_IMAGES, keyframe_frames


@pytest.mark.parametrize("args, problem", [
    (["--cameras", "0"], "--cameras must be from 1 to 16"),
    (["--cameras", "1000"], "--cameras must be from 1 to 16"),
    (["--width", "100000"], "--width must be from 16 to 4096 pixels"),
    (["--height", "0"], "--height must be from 16 to 4096 pixels"),
    (["--fps", "1e7"], "--fps must be between 1 and 1000"),
    (["--fps", "nan"], "--fps must be between 1 and 1000"),
    (["--keys", "1"], "--keys must be from 2 to 1000"),
    (["--keys", "100000"], "--keys must be from 2 to 1000"),
    (["--speed", "0"], "--speed must be from 0.01 to 100"),
    (["--speed", "inf"], "--speed must be from 0.01 to 100"),
    (["--disturbance", "nan"], "--disturbance must be from 0 to 1"),
])
def test_an_option_out_of_bounds_is_one_line_and_nothing_written(tmp_path, capsys, args, problem):
    out = tmp_path / "sess"
    assert main(["synth", "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and problem in err
    assert not out.exists()


def test_too_many_images_are_refused_with_the_count_and_size(tmp_path, capsys):
    out = tmp_path / "sess"
    frames = keyframe_frames(1000, 1000.0)
    assert main(["synth", "--out", str(out), "--keys", "1000", "--fps", "1000", "--cameras", "16"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{frames:,} frames" in err and f"{frames * 16:,} images" in err
    assert f"at most {MAX_IMAGES:,}" in err and "GB of video" in err and "lower --fps" in err
    assert not out.exists()


def test_the_frame_count_matches_the_motion_it_bounds(puppet, rng):
    from puppetcam.cli.synth import HOLD_S, MOVE_S
    from puppetcam.synth.motion import keyframe_motion

    for keys, fps in ((2, 10.0), (3, 25.0), (4, 7.0)):
        motion = keyframe_motion(puppet, rng, keys=keys, fps=fps, hold_s=HOLD_S, move_s=MOVE_S)
        assert motion.frames == keyframe_frames(keys, fps)


def test_a_bvh_clip_played_too_slowly_is_refused(tmp_path, capsys):
    """The tiny clip's 2 frames 10 s apart, played at a hundredth of their speed at 100 fps: 100,001 frames."""
    path = tmp_path / "slow.bvh"
    path.write_text(TINY_BVH.replace("Frame Time: 0.5", "Frame Time: 10"))
    assert "Frame Time: 10" in path.read_text()
    out = tmp_path / "sess"
    assert main(["synth", "--motion", str(path), "--out", str(out), "--speed", "0.01", "--fps", "100"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(path) in err and "100,001 frames" in err
    assert not out.exists()


def test_a_deepmimic_clip_played_too_slowly_is_refused(tmp_path, capsys):
    out = tmp_path / "sess"
    assert main(["synth", "--motion", "deepmimic:walk", "--out", str(out), "--speed", "0.01", "--fps", "1000"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "deepmimic:walk played at 0.01x" in err and "images" in err
    assert not out.exists()
