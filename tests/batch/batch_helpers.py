"""Tiny synthetic takes for the batch tests (two cameras, 320x240, a few frame-sets), a task that kills its own
worker process part way through a take, once, and the comparison of a batch's folders with replay's."""

import os
from pathlib import Path

import numpy as np

from puppetcam.batch import run_take
from puppetcam.batch.marker import MARKER_NAME
from puppetcam.model import default_puppet
from puppetcam.synth.motion import keyframe_motion
from puppetcam.synth.session import ring_of_cameras, write_synth_session

NAMES = ("a", "crash", "day2/c")  # the tiny takes; "crash": the one crash_once_mid_take kills a worker in
FRAMES = 14  # of each tiny take: two holds of 6 frames and a move of 2 at 10 fps


def tiny_session(folder, seed):
    """A two-camera session of two held poses, 320x240, FRAMES frame-sets; returns its folder."""
    puppet = default_puppet()
    rng = np.random.default_rng(seed)
    motion = keyframe_motion(puppet, rng, keys=2, hold_s=0.6, move_s=0.2, fps=10.0)
    cams = ring_of_cameras(2, width=320, height=240, focal_px=300.0, spread_deg=70.0)
    return write_synth_session(folder, puppet, motion, cams, rng, distractors=False)


def crash_once_mid_take(spec, *, progress=None, gather=False):
    """run_take, except that the first attempt of a take named "crash" kills its worker process after two
    frame-sets (a marker file beside the batch's output folder remembers the attempt)."""
    marker = Path(spec.out_dir).parent / f".crashed-{spec.name}"
    if spec.name != "crash" or marker.exists():
        return run_take(spec, progress=progress, gather=gather)

    class Killer:
        count = 0

        def update(self, n=1):
            self.count += n
            if progress is not None:
                progress.update(n)
            if self.count >= 2:
                marker.write_text(str(os.getpid()))
                os._exit(3)  # as a crash in a library or the out-of-memory killer would

    return run_take(spec, progress=Killer(), gather=gather)


def files_of(folder):
    folder = Path(folder)
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def assert_same_as_replay(out, replayed):
    """Every take's folder below ``out`` holds exactly the files `puppetcam replay` wrote, byte for byte, and
    the completion marker; nothing is left beside them."""
    for name, reference in replayed.items():
        got = files_of(Path(out) / name)
        assert MARKER_NAME in got, name
        del got[MARKER_NAME]
        want = files_of(reference)
        assert sorted(got) == sorted(want), name
        for f in want:
            assert got[f] == want[f], f"{name}/{f} differs from the sequential replay's"
    leftovers = [p for p in Path(out).rglob(".*") if ".partial-" in p.name or ".old-" in p.name]
    assert not leftovers, leftovers


class Bar:
    """A stand-in progress bar: the steps and the texts it was given."""

    def __init__(self):
        self.n, self.texts = 0, []

    def update(self, n=1, *, postfix=None):
        assert n >= 0
        self.n += n
        if postfix is not None:
            self.texts.append(postfix)
