"""Offline replay keys a doubtful fit with the same review note the app gives a key it captures or auto-keys."""

import pytest

from puppetcam.cli import main
from puppetcam.data import sample_session
from puppetcam.model import default_puppet
from puppetcam.pipeline import replay
from puppetcam.pipeline.review import BAD, GOOD, WARN, assess, review_note


@pytest.fixture(scope="module")
def puppet():
    return default_puppet()


@pytest.mark.parametrize("keys", ["nth", "holds"])
def test_replayed_keys_carry_the_fit_checks_note(puppet, keys):
    fits = {}
    report = replay(sample_session("keyframes"), puppet, keys=keys, nth=5,
                    on_frame=lambda fit, images, cams: fits.setdefault(fit.index, fit))
    assert len(report.timeline)
    levels = []
    for key in report.timeline:
        verdict = assess(fits[key.source_frames[0]], puppet)  # what the app checks before keying that frame
        levels.append(verdict.level)
        assert verdict.level != BAD
        assert key.review == (verdict.text if verdict.level == WARN else "")
        assert key.review == review_note(verdict)
    if keys == "nth":  # the sample has occluded markers in many frames: some keys want a look, others not
        assert WARN in levels and GOOD in levels


def test_the_replay_command_saves_the_notes(tmp_path, capsys):
    from puppetcam.project import load_project

    out = tmp_path / "out"
    assert main(["replay", str(sample_session("keyframes")), "--keys", "nth", "--nth", "5", "--out", str(out),
                 "--quiet", "--bvh-names", "mixamorig"]) == 0
    timeline = load_project(out / "animation.puppetcam").timeline
    assert (out / "animation.bvh").read_text().splitlines()[1] == "ROOT mixamorig:Hips"  # the names asked for
    flagged = [k for k in timeline if k.review]
    assert flagged and len(flagged) < len(timeline)
    assert all(line.strip() for k in flagged for line in k.review.splitlines())
