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


def test_versioned_json_errors_name_file_field_and_fix(tmp_path):
    from puppetcam import FileFormatError
    from puppetcam.fileio import read_versioned_json

    path = tmp_path / "thing.json"
    cases = [
        ('{"format": "puppetcam.thing", "version": 3}', "version: unsupported version 3.*newer puppetcam: upgrade"),
        ('{"format": "puppetcam.other", "version": 1}', "format: expected 'puppetcam.thing', got 'puppetcam.other'"),
        ('[1, 2]', "format: expected 'puppetcam.thing', got 'list'"),
        ('{"format": "puppetcam.thing",\n "version": }', "line 2: not valid JSON"),
    ]
    for text, message in cases:
        path.write_text(text)
        with pytest.raises(FileFormatError, match=message) as info:
            read_versioned_json(path, "puppetcam.thing", 1, what="thing file")
        assert str(path) in str(info.value)
    with pytest.raises(FileFormatError, match="no such thing file"):
        read_versioned_json(tmp_path / "absent.json", "puppetcam.thing", 1, what="thing file")
    path.write_text('{"format": "puppetcam.thing", "version": 1, "x": 2}')
    assert read_versioned_json(path, "puppetcam.thing", 1)["x"] == 2
