"""puppetcam.data: the bundled sample sessions by name."""

import pytest

from puppetcam import data
from puppetcam.capture import load_session
from puppetcam.synth.samples import SAMPLES


def test_every_named_sample_is_a_session_the_renderer_makes():
    assert set(data.sample_sessions()) == set(SAMPLES)  # the renderer's names and seeds are the same samples
    for name in data.sample_sessions():
        session = load_session(data.sample_session(name))
        assert len(session.cameras) == 2 and (data.sample_session(name) / "truth.json").is_file()


def test_an_unknown_name_is_refused_naming_the_known_ones():
    with pytest.raises(ValueError, match=r"'dance'.*keyframes, walk"):
        data.sample_session("dance")


def test_missing_samples_say_where_they_were_looked_for(monkeypatch, tmp_path):
    monkeypatch.setattr(data, "SAMPLES_DIR", tmp_path)
    with pytest.raises(FileNotFoundError, match="bundled sample is not there"):
        data.sample_session("walk")
