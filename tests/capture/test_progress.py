"""The stderr progress bar (lives in puppetcam.progress; tested here with the capture layer that uses it)."""

import io

import pytest

from puppetcam.progress import Progress


class FakeTTY(io.StringIO):
    def isatty(self):
        return True


def test_silent_when_not_a_terminal():
    stream = io.StringIO()
    with Progress(10, desc="work", stream=stream) as bar:
        for _ in range(10):
            bar.update(1)
    assert stream.getvalue() == "" and bar.n == 10


def test_draws_on_a_terminal_and_finishes_the_line():
    stream = FakeTTY()
    with Progress(4, desc="detecting", stream=stream, min_interval_s=0.0) as bar:
        for i in range(4):
            bar.update(1, postfix=f"found {i}")
    text = stream.getvalue()
    assert text.endswith("\n") and "\r" in text
    last = text.strip().split("\r")[-1]
    assert last.startswith("detecting: 100% |") and "4/4" in last and last.endswith("found 3")


def test_forced_unknown_total_shows_a_count():
    stream = io.StringIO()
    bar = Progress(None, desc="recording", stream=stream, force=True, min_interval_s=0.0)
    bar.update(3)
    bar.close()
    bar.close()  # closing twice is harmless
    assert "recording: 3 [" in stream.getvalue() and stream.getvalue().count("\n") == 1


def test_disable_and_bad_total():
    stream = FakeTTY()
    with Progress(3, stream=stream, disable=True) as bar:
        bar.update(3)
    assert stream.getvalue() == ""
    with pytest.raises(ValueError, match="total"):
        Progress(-1)
