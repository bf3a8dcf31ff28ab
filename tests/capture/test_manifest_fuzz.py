"""The session manifest reader against damaged and hostile manifests: every one either loads as a session whose
values are all in range, or raises FileFormatError naming the manifest (and the field, where there is one).

Seeded mutations, a few hundred per run; PUPPETCAM_FUZZ_CASES=N runs N of each kind.
"""

import copy
import re
import json
import math
import os

import numpy as np
import pytest

from puppetcam import FileFormatError
from puppetcam.capture import (CaptureError, MemorySource, MultiCapture, SessionWriter, load_session, open_session,
                               record)
from video_helpers import numbered_image

CASES = int(os.environ.get("PUPPETCAM_FUZZ_CASES", "300"))
NASTY = [None, True, False, 0, -1, 1, -640, 0.5, 1e308, -1e308, 2**63, "", "x", "cam0.avi", "../outside.avi",
         "/etc/passwd", "C:\\\\x.avi", "a\u0000b", "\udcff", [], [1, 2], [None], {}, {"a": 1}, "NaN", "1e999", 30, 640]
RAW = ["NaN", "Infinity", "-Infinity", "1e999", "-1e999", "1" + "0" * 400, "1" + "0" * 5000, "[" * 5000 + "]" * 5000,
       '"' + "x" * 100000 + '"']


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fuzz") / "take"
    cams = [MemorySource(render=numbered_image, n_frames=6, camera_id=f"cam{i}") for i in range(2)]
    with MultiCapture(cams) as multi, SessionWriter(folder, multi.properties(), fps=30.0) as writer:
        record(multi, writer)
    return folder, json.loads((folder / "session.json").read_text())


def _paths(value, prefix=()):
    """Every path into a JSON value (dict keys and list indices)."""
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _paths(v, prefix + (i,))


def _set(doc, path, value):
    target = doc
    for key in path[:-1]:
        target = target[key]
    if value is _DELETE:
        del target[path[-1]]
    else:
        target[path[-1]] = value


_DELETE = object()
_RAW = object()


def structural(doc, rng):
    """The manifest's text after replacing, deleting or adding one to three values (some written as raw JSON
    tokens json.dumps would not produce: NaN, 1e999, huge integers, deep nesting)."""
    doc = copy.deepcopy(doc)
    raw = {}
    for _ in range(int(rng.integers(1, 4))):
        paths = [p for p in _paths(doc) if p]
        path = paths[int(rng.integers(len(paths)))]
        roll = rng.random()
        if roll < 0.15:
            _set(doc, path, _DELETE)
        elif roll < 0.45:
            marker = f"@@raw{len(raw)}@@"
            raw[json.dumps(marker)] = RAW[int(rng.integers(len(RAW)))]
            _set(doc, path, marker)
        elif roll < 0.55 and isinstance(doc.get("cameras"), list) and doc["cameras"]:
            doc["cameras"].append(copy.deepcopy(doc["cameras"][0]))  # a repeated camera
        else:
            _set(doc, path, NASTY[int(rng.integers(len(NASTY)))])
    text = json.dumps(doc)
    for marker, token in raw.items():
        text = text.replace(marker, token)
    return text.encode("utf-8", "surrogatepass")


def bytewise(data, rng):
    """The manifest's bytes with a few flipped, inserted (non-UTF-8 ones too) or cut off."""
    data = bytearray(data)
    for _ in range(int(rng.integers(1, 6))):
        roll = rng.random()
        pos = int(rng.integers(len(data) + 1))
        if roll < 0.4 and data:
            data[min(pos, len(data) - 1)] = int(rng.integers(256))
        elif roll < 0.7:
            data[pos:pos] = bytes(rng.integers(0, 256, int(rng.integers(1, 8)), dtype=np.uint8))
        elif roll < 0.85:
            del data[pos:pos + int(rng.integers(1, 40))]
        else:
            data = data[:pos]
    return bytes(data)


def check_session(session):
    assert math.isfinite(session.fps) and session.fps > 0
    for cam in session.cameras:
        assert isinstance(cam.camera_id, str) and cam.camera_id
        assert 0 < cam.width <= 65536 and 0 < cam.height <= 65536 and math.isfinite(cam.fps) and cam.fps > 0
        stamps = cam.timestamps_s[np.isfinite(cam.timestamps_s)]
        assert not np.isinf(cam.timestamps_s).any() and np.all(np.diff(stamps) >= 0)
        assert cam.video.parent == session.folder and (cam.calibration is None or
                                                       cam.calibration.resolve().is_relative_to(session.folder.resolve()))


def try_load(folder, data):
    path = folder / "session.json"
    path.write_bytes(data)
    try:
        session = load_session(folder)
    except FileFormatError as exc:
        assert str(path) in str(exc) and "\n" not in str(exc)
        return "refused"
    check_session(session)
    try:  # what loads also replays (or says which file it cannot use)
        with open_session(folder) as replay:
            for _ in range(20):
                if replay.read() is None:
                    break
    except CaptureError as exc:
        assert str(folder) in str(exc)
    return "loaded"


@pytest.mark.parametrize("kind", ["structural", "bytewise"])
def test_mutated_manifests_load_or_raise_file_format_error(session, kind):
    folder, doc = session
    original = (folder / "session.json").read_bytes()
    rng = np.random.default_rng(2026 if kind == "structural" else 7)
    outcomes = {"refused": 0, "loaded": 0}
    try:
        for _ in range(CASES):
            data = structural(doc, rng) if kind == "structural" else bytewise(original, rng)
            outcomes[try_load(folder, data)] += 1
    finally:
        (folder / "session.json").write_bytes(original)
    assert outcomes["refused"] > CASES // 4  # the mutations do reach the checks


@pytest.mark.parametrize("edit,field", [
    (lambda d: d.update(fps=float("nan")), "fps"),
    (lambda d: d.update(fps=0), "fps"),
    (lambda d: d.update(fps=-30), "fps"),
    (lambda d: d.update(version=True), "version"),
    (lambda d: d.update(complete="yes"), "complete"),
    (lambda d: d.update(sets=5.0), "sets"),
    (lambda d: d["cameras"][0].update(width=-640), r"cameras\[0\].width"),
    (lambda d: d["cameras"][1].update(fps=float("inf")), r"cameras\[1\].fps"),
    (lambda d: d["cameras"][1]["timestamps_s"].__setitem__(3, float("inf")), r"cameras\[1\].timestamps_s\[3\]"),
    (lambda d: d["cameras"][1]["timestamps_s"].__setitem__(3, 0.0), r"cameras\[1\].timestamps_s\[3\]"),
    (lambda d: d["cameras"][0].update(calibration="../../elsewhere.yaml"), r"cameras\[0\].calibration"),
    (lambda d: d["cameras"][0].update(video="/etc/passwd"), r"cameras\[0\].video"),
    (lambda d: d["cameras"][0].update(id=""), r"cameras\[0\].id"),
    (lambda d: d["cameras"][0].update(state="exploded"), r"cameras\[0\].state"),
    (lambda d: d["cameras"][0].update(id="cam1"), "camera ids repeat"),
])
def test_out_of_range_fields_are_named(session, edit, field):
    folder, doc = session
    original = (folder / "session.json").read_bytes()
    doc = copy.deepcopy(doc)
    edit(doc)
    try:
        (folder / "session.json").write_text(json.dumps(doc))  # json.dumps writes NaN and Infinity as such
        with pytest.raises(FileFormatError) as err:
            load_session(folder)
    finally:
        (folder / "session.json").write_bytes(original)
    message = str(err.value)
    # a field named; or, for NaN and Infinity (which JSON does not have), the line holding it
    assert re.search(field, message) or "is not a number" in message, message
    assert str(folder / "session.json") in message


@pytest.mark.parametrize("data,problem", [
    (b"\xff\xfe{}", "UTF-8"),
    (b'{"format": "puppetcam.session", "version": 1, "fps": 3', "truncated"),
    (b'{"format": "puppetcam.session", "version": 1, "sets": ' + b"9" * 5000 + b"}", "too large"),
    (b"[" * 100000 + b"]" * 100000, "nested more than"),
    (b"[]", "not a session manifest"),
])
def test_unreadable_manifests_name_the_file(session, data, problem):
    folder, _ = session
    original = (folder / "session.json").read_bytes()
    try:
        (folder / "session.json").write_bytes(data)
        with pytest.raises(FileFormatError, match=problem) as err:
            load_session(folder)
    finally:
        (folder / "session.json").write_bytes(original)
    assert str(folder / "session.json") in str(err.value)
