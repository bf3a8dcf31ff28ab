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


# --- the reading layer --------------------------------------------------------------------------------------------

import errno
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from puppetcam import FileFormatError
from puppetcam.fields import FieldReader
from puppetcam.fileio import atomic_write_bytes, clean_stale_temp_files, parse_json, read_bytes, read_json, read_toml


def _refused(match, call, *args, **kwargs):
    with pytest.raises(FileFormatError, match=match) as info:
        call(*args, **kwargs)
    assert "\n" not in str(info.value)
    return info.value


def test_a_file_too_big_is_refused_naming_the_limit(tmp_path):
    path = tmp_path / "big.json"
    path.write_bytes(b"[" + b"0," * 600 + b"0]")
    err = _refused("more than the 1 KiB a thing file may be", read_json, path, what="thing file", max_bytes=1024)
    assert str(path) in str(err) and err.field == ""
    assert len(read_json(path, max_bytes=4096)) == 601


def test_only_regular_files_are_read(tmp_path):
    _refused("is a folder, not a thing", read_bytes, tmp_path, what="thing")
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    _refused("not a regular file", read_bytes, fifo)  # without blocking on the pipe
    _refused("no such thing", read_bytes, tmp_path / "absent", what="thing")


@pytest.mark.parametrize("data,field,problem", [
    (b'{"a": 1,\n "b": "\xff"}', "line 2", "not UTF-8 text"),
    (b"[" * 200 + b"]" * 200, "line 1", "nested more than 64 deep"),
    (b'{"n": 1' + b"0" * 400 + b"}", "line 1", "integer 1000.* is too large"),
    (b'{"x": 1e400}', "line 1", "1e400 is too large for a float"),
    (b'{"x": [1,\n NaN]}', "line 2", "NaN is not a number"),
    (b'{"x": -Infinity}', "line 1", "-Infinity is not a number"),
    (b'{"a": 1, "a": 2}', "line 1", "'a' appears twice"),
    (b'{"a": [1, 2', "line 1", "truncated"),
    (b"  \n", "", "the file is empty"),
    (b'{"a" 1}', "line 1", "not valid JSON at line 1 column 6"),
])
def test_json_faults_are_one_file_format_error(tmp_path, data, field, problem):
    path = tmp_path / "doc.json"
    path.write_bytes(data)
    err = _refused(problem, read_json, path)
    assert err.field == field and str(path) in str(err)


def test_json_that_is_fine(tmp_path):
    path = tmp_path / "doc.json"
    path.write_bytes('\ufeff{"s": "[[[[{{{{", "n": -9223372036854775807, "x": 1e-400, "deep": [[[1]]]}'.encode())
    assert read_json(path) == {"s": "[[[[{{{{", "n": -(2**63 - 1), "x": 0.0, "deep": [[[1]]]}
    assert parse_json('["' + "[" * 500 + '"]', "text") == ["[" * 500]  # brackets in strings do not count


def test_toml_faults_name_the_line(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text('a = 1\nb = [1, 2\nc = 3\n')
    err = _refused("not valid TOML", read_toml, path)
    assert err.field.startswith("line ")
    path.write_text("a = " + "[" * 100 + "]" * 100 + "\n")
    _refused("nested more than 64 deep", read_toml, path)
    path.write_text("# [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[\na = 'x[[[[[[[[[[[[[['\n"
                    "b = 1" + "0" * 5000 + "\n")
    _refused("not valid TOML", read_toml, path)  # Python's int() limit, not a ValueError escaping
    path.write_bytes(b"a = '\xe9'\n")
    _refused("line 1: not UTF-8", read_toml, path)


def test_the_field_reader_checks_type_range_and_finiteness():
    r = FieldReader("f.json")
    doc = {"n": 3, "x": 2.5, "b": True, "s": "0.3", "l": ["pelvis"], "z": None, "o": {"k": [1, 2]}, "inf": math.inf,
           "big": 10**400}
    assert r.number(doc, "n") == 3.0 and r.integer(doc, "n", lo=0, hi=3) == 3 and r.boolean(doc, "b") is True
    assert r.number(doc, "missing", default=7.0) == 7.0 and r.object(doc, "z", default=None) is None
    assert r.string(doc, "s") == "0.3" and r.list(doc, "l", min_len=1) == ["pelvis"]
    assert r.number(doc["o"]["k"], 1, "o.k") == 2.0
    cases = [
        (lambda: r.number(doc, "s"), "s: must be a number, got '0.3'"),
        (lambda: r.number(doc, "b"), "b: must be a number, got true"),
        (lambda: r.integer(doc, "x"), "x: must be an integer, got 2.5"),
        (lambda: r.boolean(doc, "n"), "n: must be true or false, got 3"),
        (lambda: r.string(doc, "l", "joints[2]"), r"joints\[2\].l: must be a string, got a list \['pelvis'\]"),
        (lambda: r.object(doc, "z"), "z: must be an object, got null"),
        (lambda: r.number(doc, "inf"), "inf: must be a finite number, got inf"),
        (lambda: r.number(doc, "big"), "big: must be a number, got .* \\(too large\\)"),
        (lambda: r.integer(doc, "big"), "big: must be an integer"),
        (lambda: r.number(doc, "x", lo=0, hi=1), r"x: must be a number in \[0, 1\], got 2.5"),
        (lambda: r.number(doc, "x", positive=True, hi=1), r"x: must be a number in \(0, 1\], got 2.5"),
        (lambda: r.integer(doc, "n", lo=4), "n: must be an integer >= 4, got 3"),
        (lambda: r.number(doc, "nope"), "nope: missing"),
        (lambda: r.number(doc["l"], 3, "l"), r"l\[3\]: missing"),
        (lambda: r.number(doc["l"], "k", "l"), "l: must be an object, got a list"),
        (lambda: r.list(doc, "l", min_len=2), "l: must hold at least 2 items, got 1"),
        (lambda: r.string(doc, "s", choices=("a", "b")), "s: must be one of a, b; got '0.3'"),
        (lambda: r.known(doc, {"n"}), "b: unknown field"),
        (lambda: r.array(doc, "o", shape=(2,)), "o: must be a list of 2 of numbers, got an object"),
        (lambda: r.array(doc["o"], "k", "o", shape=(3,)), "o.k: must be a list of 3 of numbers, got a list"),
        (lambda: r.array({"K": [[1, 2], [3, "4"]]}, "K", shape=(2, 2)), r"K\[1\]\[1\]: must be a number, got '4'"),
        (lambda: r.array({"t": [1, math.nan, 3]}, "t", shape=(3,)), r"t\[1\]: must be a finite number, got nan"),
        (lambda: r.array({"t": [1, 5, 3]}, "t", shape=(3,), hi=4), r"t\[1\]: must be a number <= 4, got 5"),
        (lambda: r.rotation({"R": [[1, 0, 0], [0, 1, 0], [0, 0, 2]]}, "R"), "R: is not a rotation matrix"),
        (lambda: r.rotation({"R": [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}, "R"), "R: is not a rotation matrix"),
        (lambda: r.header({"format": "a", "version": 2}, "a", 1), "version: unsupported version 2; .*newer puppetcam"),
        (lambda: r.header({"format": "a", "version": True}, "a", 1), "version: unsupported version true"),
        (lambda: r.header([], "a", 1), "format: expected 'a', got 'list'"),
    ]
    for call, message in cases:
        with pytest.raises(FileFormatError, match=message) as info:
            call()
        assert str(info.value).startswith("f.json: ") and "\n" not in str(info.value)
    a = r.array({"p": [[1, 2], None, [3, None]]}, "p", shape=(None, 2), nullable=True)
    assert a.shape == (3, 2) and np.isnan(a[1]).all() and np.isnan(a[2, 1]) and a[2, 0] == 3
    assert r.array({"e": []}, "e", shape=(None, 2)).shape == (0, 2)
    with pytest.raises(FileFormatError, match=r"f.json: cameras\[0\]: bad thing"), r.checking("cameras[0]"):
        raise ValueError("bad thing")


def test_a_file_format_error_is_one_short_line():
    err = FileFormatError("/x/p.json", "joints[1]\n.name", "first line\nsecond line " + "y" * 1000)
    assert "\n" not in str(err) and len(str(err)) < 420
    assert str(err).startswith("/x/p.json: joints[1] .name: first line second line y")
    assert err.problem.startswith("first line\n") and err.field == "joints[1]\n.name"  # kept as given


# --- atomic saves: leftovers of killed saves, errors naming the user's path ------------------------------------

KILLED_SAVE = r"""
import os, signal, sys
import puppetcam.fileio as fileio
fileio.os.replace = lambda src, dst: os.kill(os.getpid(), signal.SIGKILL)  # killed between write and rename
fileio.atomic_write_bytes(sys.argv[1], b"new" * 1000)
"""


def _killed_save(path):
    out = subprocess.run([sys.executable, "-c", KILLED_SAVE, str(path)], capture_output=True, timeout=120)
    assert out.returncode == -signal.SIGKILL


def test_the_next_save_removes_what_a_killed_save_left(tmp_path):
    path = tmp_path / "doc.json"
    atomic_write_bytes(path, b"old")
    for _ in range(3):  # each killed save first removes what the one before it left
        _killed_save(path)
    left = [p.name for p in tmp_path.iterdir() if p.name != "doc.json"]
    assert len(left) == 1 and left[0].startswith(".doc.json.") and left[0].endswith(".tmp")
    assert path.read_bytes() == b"old"
    atomic_write_bytes(path, b"newer")
    assert [p.name for p in tmp_path.iterdir()] == ["doc.json"] and path.read_bytes() == b"newer"


def test_stale_temp_cleaning_touches_only_abandoned_temps_of_that_file(tmp_path):
    path = tmp_path / "doc.json"
    path.write_text("{}")
    own = os.getpid()
    keep = [f".doc.json.{own}.abcdefgh.tmp",  # a live pid, young: a save between creating and locking it
            ".other.json.999999999.abcdefgh.tmp", ".doc.json.999999999.abcdefgh.tmp.bak", "doc.json.1.abcdefgh.tmp",
            ".doc.json.999999999.ABCDEFGH.tmp"]
    gone = [".doc.json.999999999.abcdefgh.tmp",  # a pid that does not exist
            f".doc.json.{own}.old_temp.tmp",  # a live pid but old: a reused pid, not a save
            ".doc.json.zyxwvuts.tmp"]  # the form without pid, old
    for name in keep + gone:
        (tmp_path / name).write_text("x")
    old = time.time() - 3600
    for name in gone[1:]:
        os.utime(tmp_path / name, (old, old))
    (tmp_path / ".doc.json.999999998.linklink.tmp").symlink_to(path)  # never through or of a link
    removed = clean_stale_temp_files(path)
    assert sorted(p.name for p in removed) == sorted(gone)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(keep + ["doc.json", ".doc.json.999999998.linklink.tmp"])
    assert path.read_text() == "{}"


LOCKED_TEMP = r"""
import fcntl, os, sys, time
fd = os.open(sys.argv[1], os.O_WRONLY | os.O_CREAT)
fcntl.flock(fd, fcntl.LOCK_EX)
print("locked", flush=True)
time.sleep(60)
"""


def test_a_save_in_progress_in_another_process_is_left_alone(tmp_path):
    path = tmp_path / "doc.json"
    tmp = tmp_path / ".doc.json.999999999.abcdefgh.tmp"  # even with a pid that looks dead and an old date
    child = subprocess.Popen([sys.executable, "-c", LOCKED_TEMP, str(tmp)], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "locked"
        os.utime(tmp, (time.time() - 3600,) * 2)
        assert clean_stale_temp_files(path) == [] and tmp.exists()
        atomic_write_bytes(path, b"mine")
        assert tmp.exists() and path.read_bytes() == b"mine"
    finally:
        child.kill()
        child.wait()
    assert clean_stale_temp_files(path) == [tmp]  # its lock went with it


SAVER = r"""
import sys
from puppetcam.fileio import atomic_write_bytes
for n in range(int(sys.argv[3])):
    atomic_write_bytes(sys.argv[1], sys.argv[2].encode() * 2000)
"""


def test_two_processes_saving_one_file_at_once(tmp_path):
    path = tmp_path / "doc.json"
    savers = [subprocess.Popen([sys.executable, "-c", SAVER, str(path), tag, "150"], stderr=subprocess.PIPE,
                               text=True) for tag in ("a", "b")]
    for p in savers:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err  # neither removed the other's temporary file under it
    assert path.read_bytes() in (b"a" * 2000, b"b" * 2000)
    assert [p.name for p in tmp_path.iterdir()] == ["doc.json"]


def test_write_errors_name_the_users_path(tmp_path, monkeypatch):
    import puppetcam.fileio as fileio

    path = tmp_path / "doc.json"

    def no_space(fd):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / ".doc.json.1.abcdefgh.tmp"))
    monkeypatch.setattr(fileio.os, "fsync", no_space)
    with pytest.raises(OSError) as info:
        atomic_write_bytes(path, b"x")
    assert str(info.value) == f"{path}: cannot save: No space left on device"
    assert info.value.errno == errno.ENOSPC and ".tmp" not in str(info.value)
    monkeypatch.undo()

    def refused(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", str(tmp_path / ".doc.json.1.zzzzzzzz.tmp"))
    monkeypatch.setattr(fileio.tempfile, "mkstemp", refused)
    with pytest.raises(PermissionError, match=f"^{path}: cannot save: Permission denied$"):
        atomic_write_bytes(path, b"x")
    assert list(tmp_path.iterdir()) == []


def test_solve_json_replaces_a_symlink_not_its_target(tmp_path, capsys):
    from puppetcam.cli import main

    target = tmp_path / "elsewhere.json"
    target.write_text("precious")
    link = tmp_path / "result.json"
    link.symlink_to(target)
    assert main(["solve", "--seed", "1", "--json", str(link)]) == 0
    assert target.read_text() == "precious" and not link.is_symlink()
    assert read_json(link)["format"] == "puppetcam.solve_result"  # valid JSON: NaN written as null
    assert sorted(p.name for p in tmp_path.iterdir()) == ["elsewhere.json", "result.json"]
