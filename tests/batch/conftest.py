import shutil

import pytest

from batch_helpers import NAMES, tiny_session


@pytest.fixture(scope="session")
def tiny_takes(tmp_path_factory):
    """A folder of three tiny sessions, one of them a level down (never changed: copy it with ``sessions``)."""
    root = tmp_path_factory.mktemp("batch") / "sessions"
    for i, name in enumerate(NAMES):
        tiny_session(root / name, 100 + i)
    return root


@pytest.fixture
def sessions(tiny_takes, tmp_path):
    """A copy of the tiny sessions this test may damage."""
    return shutil.copytree(tiny_takes, tmp_path / "sessions")


@pytest.fixture(scope="session")
def replayed(tiny_takes, tmp_path_factory):
    """{take name: the folder `puppetcam replay --keys every` wrote for it} (the reference outputs)."""
    from puppetcam.cli import main

    out = tmp_path_factory.mktemp("replayed")
    for name in NAMES:
        assert main(["replay", str(tiny_takes / name), "--out", str(out / name), "--keys", "every", "--quiet"]) == 0
    return {name: out / name for name in NAMES}
