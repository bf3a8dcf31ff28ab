"""Replay speed of one take with ``workers=1`` and ``workers=N``: frame-sets per second, their ratio, and a check
that every run gave the same result to the last bit.

The runs are interleaved (a round replays the take once with each ``workers``, the order reversed every other
round, so a change in the machine's load falls on both) and each is summarised by its median over the rounds.
Besides the wall-clock rate each run records how many cores it kept busy (its process CPU time over its wall
time): on a machine shared with other jobs, a ratio under the target with ~1 core used says the cores were not
there to be had, not that the threads did not overlap.
"""

from __future__ import annotations

import dataclasses
import os
import statistics
import struct
import threading
import time
from pathlib import Path

import numpy as np

from ..model.puppet import Puppet
from ..pipeline import replay
from ..pipeline.parallel import check_workers, cpu_count


def bits(value):
    """``value`` as nested tuples of plain values, every float by its bytes (NaN equal to NaN of the same bits,
    -0.0 not equal to 0.0), arrays by dtype, shape and bytes: two results are identical when their bits are."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return (type(value).__name__,) + tuple((f.name, bits(getattr(value, f.name)))
                                                for f in dataclasses.fields(value))
    if isinstance(value, np.ndarray):
        return ("array", value.dtype.str, value.shape, value.tobytes())
    if isinstance(value, (list, tuple)):
        return tuple(bits(v) for v in value)
    if isinstance(value, dict):
        return tuple(sorted((str(k), bits(v)) for k, v in value.items()))
    if isinstance(value, (float, np.floating)):
        return ("float", struct.pack("<d", float(value)))
    if isinstance(value, np.generic):
        return bits(value.item())
    return value


def report_bits(report):
    """The bits of what a replay made: every FrameRow, every key, the cameras."""
    return bits((report.rows, report.timeline.keys, report.cameras))


def headroom(threads, *, size=1 << 15, repeats=150):
    """How many cores' worth of GIL-free work ``threads`` threads get done right now: the time of ``threads``
    units of work on one thread over their time on ``threads`` threads at once (numpy's sine of an array that
    fits the cache: compute-bound and run without the GIL). About ``threads`` on an idle machine, less when other jobs hold cores."""
    x = np.linspace(1.0, 2.0, size)
    outs = [np.empty_like(x) for _ in range(threads)]

    def unit(out):
        for _ in range(repeats):
            np.sin(x, out=out)

    t0 = time.perf_counter()
    for out in outs:
        unit(out)
    alone = time.perf_counter() - t0
    workers = [threading.Thread(target=unit, args=(out,), name="bench-headroom") for out in outs]
    t0 = time.perf_counter()
    for t in workers:
        t.start()
    for t in workers:
        t.join()
    return alone / (time.perf_counter() - t0)


def run(puppet: Puppet, session, *, workers_list=(1, 2), rounds=3, keys="every"):
    """Replay ``session`` ``rounds`` times with each of ``workers_list`` (interleaved); the first entry is the
    reference of the ratios.

    Returns
    -------
    dict
        ``config``; per workers (as a string) the ``frame_sets_per_s`` and ``cores_used`` of every round, their
        medians, ``ratio`` (median rate over the reference's median rate) and ``paired_ratio`` (median over the
        rounds of the rate over the same round's reference rate); ``headroom`` per round (:func:`headroom` of
        the most workers: what the machine had to give); ``identical`` (every run's rows, keys and
        cameras the same bits as the reference's first run) and ``differences`` (the runs that were not).
    """
    workers_list = [check_workers(w, name="workers_list entry") for w in workers_list]
    if not workers_list:
        raise ValueError("workers_list must name at least one workers count")
    if isinstance(rounds, bool) or not isinstance(rounds, int) or rounds < 1:
        raise ValueError(f"rounds must be a whole number >= 1, got {rounds!r}")
    session = Path(session)
    for w in workers_list:  # compile the kernels and warm the caches (and the file cache) for every setting
        replay(session, puppet, keys=keys, workers=w)
    rates = {w: [] for w in workers_list}
    cores = {w: [] for w in workers_list}
    reference, differences, report = None, [], None
    probe = []
    for r in range(rounds):
        probe.append(headroom(max(workers_list)))
        for w in (workers_list if r % 2 == 0 else workers_list[::-1]):
            cpu0, t0 = time.process_time(), time.perf_counter()
            report = replay(session, puppet, keys=keys, workers=w)
            wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
            rates[w].append(report.frames / wall)
            cores[w].append(cpu / wall)
            got = report_bits(report)
            if reference is None:
                reference = got
            elif got != reference:
                differences.append({"round": r, "workers": w})
    ref = workers_list[0]
    med = {w: statistics.median(v) for w, v in rates.items()}
    out = {
        "config": {"session": str(session), "frames": report.frames, "cameras": len(report.cameras),
                   "size": [report.cameras[0].width, report.cameras[0].height], "keys": keys,
                   "workers_list": workers_list, "rounds": rounds, "cores": cpu_count(),
                   "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None},
        "workers": {str(w): {
            "frame_sets_per_s": rates[w], "median_frame_sets_per_s": med[w],
            "cores_used": cores[w], "median_cores_used": statistics.median(cores[w]),
            "ratio": med[w] / med[ref],
            "paired_ratio": statistics.median(a / b for a, b in zip(rates[w], rates[ref])),
        } for w in workers_list},
        "headroom": probe, "median_headroom": statistics.median(probe),
        "identical": not differences,
        "differences": differences,
    }
    return out


def format_table(report):
    """The report as a table: a row per workers count."""
    c = report["config"]
    load = c.get("load_average")
    lines = [f"session  {c['session']} ({c['frames']} frame-sets, {c['cameras']} cameras, "
             f"{c['size'][0]}x{c['size'][1]}), {c['rounds']} interleaved rounds, {c['cores']} cores"
             + (f", load average {load[0]:.2f} at the end" if load else ""),
             f"{'workers':<9}{'sets/s':>9}{'ratio':>8}{'paired':>8}{'cores used':>12}   per round sets/s"]
    for w, row in report["workers"].items():
        rounds = " ".join(f"{v:.0f}" for v in row["frame_sets_per_s"])
        lines.append(f"{w:<9}{row['median_frame_sets_per_s']:>9.1f}{row['ratio']:>8.2f}{row['paired_ratio']:>8.2f}"
                     f"{row['median_cores_used']:>12.2f}   {rounds}")
    lines.append(f"headroom: {report['median_headroom']:.2f} (GIL-free work on {max(c['workers_list'])} threads "
                 f"over one, the machine's share for this run; per round "
                 + " ".join(f"{v:.2f}" for v in report["headroom"]) + ")")
    lines.append("identical results: " + ("yes (every FrameRow, key and camera, to the last bit)"
                                          if report["identical"] else f"NO: {report['differences']}"))
    return "\n".join(lines)
