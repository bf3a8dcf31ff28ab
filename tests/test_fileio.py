import os

import pytest

from puppetcam.fileio import atomic_write_text


def test_atomic_save_keeps_ordinary_permissions(tmp_path):
    path = tmp_path / "doc.json"
    atomic_write_text(path, "{}")
    umask = os.umask(0)
    os.umask(umask)
    assert os.stat(path).st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's private 0o600
    os.chmod(path, 0o640)
    atomic_write_text(path, "{}")
    assert os.stat(path).st_mode & 0o777 == 0o640  # an existing file keeps its own
    assert [p.name for p in tmp_path.iterdir()] == ["doc.json"]  # no temporary left behind


def test_atomic_save_into_a_missing_folder(tmp_path):
    with pytest.raises(OSError, match="does not exist"):
        atomic_write_text(tmp_path / "nope" / "doc.json", "{}")
