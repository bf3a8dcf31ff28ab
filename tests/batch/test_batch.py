"""``puppetcam batch`` in this process and on local worker processes: the outputs replay writes, resumability,
atomic reruns, and every bad input with its message."""

import json
import os
import shutil
import threading
from pathlib import Path

import pytest

from batch_helpers import FRAMES, NAMES, Bar, assert_same_as_replay, crash_once_mid_take, files_of
from puppetcam.batch import ProcessExecutor, ReplayOptions, find_takes, plan_batch, run_batch
from puppetcam.batch.marker import MARKER_NAME
from puppetcam.cli import main


def batch(*argv):
    return main(["batch", *map(str, argv), "--quiet"])


def test_every_take_gets_what_replay_writes(tiny_takes, replayed, tmp_path, capsys):
    assert batch(tiny_takes, "--out", tmp_path / "out", "--keys", "every", "-j", "1") == 0
    assert_same_as_replay(tmp_path / "out", replayed)
    out = capsys.readouterr().out
    for name in NAMES:
        assert f"{name} " in out
    assert f"{3 * FRAMES}" in out and "3 takes: 3 done" in out
    marker = json.loads((tmp_path / "out" / "day2/c" / MARKER_NAME).read_text())
    assert marker["format"] == "puppetcam.batch-take" and marker["result"]["frames"] == FRAMES
    assert marker["inputs"]["options"]["keys"] == "every"


def test_complete_takes_are_skipped_until_forced_or_the_options_change(tiny_takes, tmp_path, capsys):
    out = tmp_path / "out"
    assert batch(tiny_takes, "--out", out, "-j", "1") == 0
    before = {n: files_of(out / n) for n in NAMES}
    stamps = {n: (out / n / MARKER_NAME).stat().st_mtime_ns for n in NAMES}
    capsys.readouterr()
    assert batch(tiny_takes, "--out", out, "-j", "1") == 0
    text = capsys.readouterr().out
    assert "3 takes: 3 skipped" in text and f"{3 * FRAMES}" in text  # the skipped takes' figures still count
    assert {n: (out / n / MARKER_NAME).stat().st_mtime_ns for n in NAMES} == stamps

    (out / "a" / "frames.csv").unlink()  # incomplete outputs: that take again, only that one
    assert batch(tiny_takes, "--out", out, "--list") == 0
    listing = dict(line.split(maxsplit=1) for line in capsys.readouterr().out.splitlines())
    assert listing == {"a": "replay (frames.csv is missing or changed)", "crash": "complete, skip",
                       "day2/c": "complete, skip"}
    assert batch(tiny_takes, "--out", out, "-j", "1") == 0
    text = capsys.readouterr().out
    assert "1 done, 2 skipped" in text and (out / "a" / "frames.csv").read_bytes() == before["a"]["frames.csv"]

    assert batch(tiny_takes, "--out", out, "-j", "1", "--keys", "every") == 0  # other options: other outputs
    assert "3 takes: 3 done" in capsys.readouterr().out
    assert json.loads((out / "a" / MARKER_NAME).read_text())["inputs"]["options"]["keys"] == "every"

    assert batch(tiny_takes, "--out", out, "-j", "1", "--keys", "every", "--force") == 0
    assert "3 takes: 3 done" in capsys.readouterr().out


def test_a_failing_rerun_leaves_the_finished_outputs(sessions, tmp_path, capsys):
    out = tmp_path / "out"
    assert batch(sessions, "--out", out, "-j", "1") == 0
    before = files_of(out / "a")
    for cam in ("cam0.avi", "cam1.avi"):
        (sessions / "a" / cam).write_bytes(b"not a video" * 100)
    capsys.readouterr()
    assert batch(sessions, "--out", out, "-j", "1", "--force") == 1
    text = capsys.readouterr().out
    assert "a" in text and "failed" in text and "cam0.avi" in text and "2 done, 1 failed" in text
    assert files_of(out / "a") == before  # byte for byte, marker included
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_a_corrupt_session_is_reported_and_the_others_finish(sessions, tmp_path, capsys):
    (sessions / "crash" / "session.json").write_text('{"format": "puppetcam.session", "version": 1, "fps": "x"')
    assert batch(sessions, "--out", tmp_path / "out", "-j", "1") == 1
    text = capsys.readouterr().out
    line = next(ln for ln in text.splitlines() if ln.startswith("  crash:"))
    assert "session.json" in line
    assert (tmp_path / "out" / "a" / MARKER_NAME).is_file() and (tmp_path / "out" / "day2/c" / MARKER_NAME).is_file()
    assert not (tmp_path / "out" / "crash").exists()


def test_a_truncated_video_is_replayed_as_far_as_it_goes_and_said(sessions, tmp_path, capsys):
    video = sessions / "a" / "cam1.avi"
    os.truncate(video, video.stat().st_size // 2)
    assert batch(sessions, "--out", tmp_path / "out", "-j", "1") == 0
    text = capsys.readouterr().out
    assert "done*" in text
    warning = " ".join(ln for ln in text.splitlines() if ln.startswith("  a:"))
    assert "cam1" in warning and "truncated" in warning


def test_a_folder_batch_did_not_write_is_not_replaced_unless_forced(tiny_takes, tmp_path, capsys):
    mine = tmp_path / "out" / "a" / "notes.txt"
    mine.parent.mkdir(parents=True)
    mine.write_text("the animator's notes")
    assert batch(tiny_takes, "--out", tmp_path / "out", "-j", "1") == 1
    assert "did not write" in capsys.readouterr().out and mine.read_text() == "the animator's notes"
    assert batch(tiny_takes, "--out", tmp_path / "out", "-j", "1", "--force") == 0
    assert not mine.exists() and (mine.parent / MARKER_NAME).is_file()


@pytest.mark.parametrize("case", ["empty", "missing", "bad list"])
def test_no_sessions(tmp_path, capsys, case):
    source = tmp_path / "nothing"
    if case == "empty":
        (source / "sub").mkdir(parents=True)
    elif case == "bad list":
        source = tmp_path / "takes.txt"
        source.write_text("# takes\nnot_there\n")
    assert batch(source, "--out", tmp_path / "out") == 2
    err = capsys.readouterr().err
    assert str(source) in err
    assert {"empty": "no sessions found", "missing": "no such", "bad list": "line 2"}[case] in err


def test_sessions_for_different_puppets_are_refused(sessions, tmp_path, capsys, puppet):
    from puppetcam.model import save_puppet
    import dataclasses

    save_puppet(dataclasses.replace(puppet, name="tall-puppet", height_m=0.45), sessions / "crash" / "puppet.toml")
    assert batch(sessions, "--out", tmp_path / "out") == 2
    err = capsys.readouterr().err
    assert "different puppets" in err and "tall-puppet" in err and "mannequin" in err and "crash" in err
    assert not (tmp_path / "out" / "a").exists()


def test_a_given_puppet_replays_every_take_and_replay_uses_a_sessions_own(sessions, tmp_path, capsys, puppet):
    """--puppet wins over a take's own puppet.toml (re-solving a shoot with a newly measured puppet); without it
    `puppetcam replay` of such a session uses the session's puppet, as a batch does, so their outputs agree."""
    import dataclasses

    from puppetcam.model import save_puppet
    from puppetcam.project import load_project

    tall = dataclasses.replace(puppet, name="tall-puppet", height_m=0.45)
    save_puppet(tall, sessions / "crash" / "puppet.toml")
    given = tmp_path / "given.toml"
    save_puppet(dataclasses.replace(puppet, name="given-puppet"), given)
    assert batch(sessions, "--out", tmp_path / "out", "--puppet", given, "-j", "1") == 0
    for name in NAMES:
        assert load_project(tmp_path / "out" / name / "animation.puppetcam").puppet.name == "given-puppet"

    assert main(["replay", str(sessions / "crash"), "--out", str(tmp_path / "own"), "--quiet"]) == 0
    assert "the session's own" in capsys.readouterr().out
    assert load_project(tmp_path / "own" / "animation.puppetcam").puppet.name == "tall-puppet"
    assert batch(sessions / "crash", "--out", tmp_path / "batch_own", "-j", "1") == 0
    got = files_of(tmp_path / "batch_own" / "crash")
    del got[MARKER_NAME]
    assert got == files_of(tmp_path / "own")


def test_an_output_folder_that_cannot_be_written(tiny_takes, tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    assert batch(tiny_takes, "--out", blocker / "out") == 2
    assert "cannot write there" in capsys.readouterr().err
    if os.geteuid() != 0:  # root writes into read-only folders
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o555)
        assert batch(tiny_takes, "--out", ro) == 2
        assert "cannot write there" in capsys.readouterr().err


def test_a_scheduler_that_does_not_answer(tiny_takes, tmp_path, capsys):
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    code = []
    worker = threading.Thread(target=lambda: code.append(batch(tiny_takes, "--out", tmp_path / "out", "--dask",
                                                               f"tcp://127.0.0.1:{port}", "--dask-timeout", "2")))
    worker.start()
    worker.join(timeout=120)  # a hang would fail here, not stall the suite
    assert code == [2]
    err = capsys.readouterr().err
    assert f"tcp://127.0.0.1:{port}" in err and "no Dask scheduler answered" in err and "--dask local" in err


def test_a_take_pickles_whole(tiny_takes, tmp_path):
    import pickle

    from puppetcam.batch import TakeSpec

    options = ReplayOptions(keys="nth", nth=3, colours=("a.json",), calibrations=(None, "c.yaml"), height_m=1.8)
    spec = TakeSpec("a", str(tiny_takes / "a"), "puppet.toml", str(tmp_path / "out" / "a"), options)
    assert pickle.loads(pickle.dumps(spec)) == spec
    assert options.colours[0] == str((Path.cwd() / "a.json").resolve())  # absolute: a worker runs elsewhere
    assert options.calibrations[0] is None and "workers" not in options.identity()


def test_takes_are_named_by_their_path_below_the_folder_searched(tiny_takes, tmp_path):
    assert [t.name for t in find_takes(tiny_takes)] == list(NAMES)
    listing = tmp_path / "takes.txt"
    listing.write_text(f"# two takes\n{tiny_takes / 'day2/c'}\n{tiny_takes / 'a'}  # the first\n")
    assert [t.name for t in find_takes(listing)] == ["c", "a"]
    other = shutil.copytree(tiny_takes / "day2", tmp_path / "day3")  # another session called c
    with pytest.raises(ValueError, match="two takes named 'c'"):
        find_takes([listing, other])
    assert [t.name for t in find_takes([tiny_takes / "a", tiny_takes / "a"])] == ["a"]


def test_local_processes_match_and_survive_a_worker_killed_mid_take(tiny_takes, replayed, tmp_path):
    plan = plan_batch([tiny_takes], tmp_path / "out", ReplayOptions(keys="every"))
    seen, bar = [], Bar()
    with ProcessExecutor(2, task=crash_once_mid_take) as executor:
        report = run_batch(plan, executor, on_result=lambda r: seen.append(r.name), progress=bar)
    assert [r.status for r in report.results] == ["done"] * 3, [r.error for r in report.results]
    assert sorted(seen) == sorted(NAMES) and bar.n == plan.frames == 3 * FRAMES  # the retry counted once
    assert (tmp_path / "out" / ".crashed-crash").is_file()  # the first attempt did die
    assert_same_as_replay(tmp_path / "out", replayed)
