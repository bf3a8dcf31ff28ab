"""SourceSpec.sample: the bundled recordings by name, a wrong name named with the known ones."""

import pytest

from puppetcam.data import sample_session
from puppetcam.pipeline.sources import SourceSpec


def test_a_sample_is_the_bundled_session():
    assert SourceSpec.sample("walk").paths == (str(sample_session("walk")),)
    assert SourceSpec.sample().is_session


@pytest.mark.parametrize("name, words", [("dance", ["unknown sample recording 'dance'", "keyframes, walk"]),
                                         ("shots", ["'shots' is a shot folder", "puppetcam shots shots"]),
                                         ("../walk", ["unknown sample recording '../walk'"])])
def test_a_wrong_sample_is_named_with_the_known_ones(name, words):
    with pytest.raises(ValueError) as err:
        SourceSpec.sample(name)
    assert all(w in str(err.value) for w in words), str(err.value)

