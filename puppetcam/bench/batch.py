"""``puppetcam bench batch``: a batch of bundled-size takes sequential, on local processes and on a Dask
LocalCluster, and a simulated scaling table from the measured costs.

The takes are copies of the bundled sessions (``keyframes`` and ``walk`` in turn: two cameras, 640x480, 86-90
frame-sets) in a temporary folder. Each parallel executor is measured in rounds of its own, each round the
sequential replay and then the executor, so the ratios compare runs made under the same load: first the local
processes, then, with the processes gone, the Dask LocalCluster (up only for its rounds: an idle cluster still
takes CPU, which the processes' rounds would have paid). The executor stays up for all its rounds; the first
round is cold (worker processes start and load the solver's compiled loops from numba's cache) and is reported
apart; the ratios are medians over the later rounds, of each round's sequential time over the executor's.

The scaling table is computed, not measured: list scheduling of the takes in submission order onto W identical
workers, each take costing its measured sequential time plus Dask's measured per-task round trip (submit and
gather of a no-op task), and the scheduler handing out at most one task per measured dispatch interval (a
mapped batch of no-op tasks, its wall time over its count). It leaves out what a real cluster adds: reading the
sessions from shared storage, sending gathered outputs back, workers slower or faster than this machine's.
"""

from __future__ import annotations

import heapq
import math
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

SAMPLES = ("keyframes", "walk")
WORKERS = (1, 2, 4, 8, 16, 32, 64)
BATCH_SIZES = (8, 64, 512)
TARGETS = {"processes": 1.8, "dask": 1.7}
WITHIN_TAKE_TARGET = 1.6  # one take, replay's workers=2 over workers=1


def _noop(x):
    return x


def make_takes(folder, n, samples=SAMPLES):
    """``n`` copies of the bundled sessions, taken in turn, as ``folder/take01`` ...; returns {name: sample}."""
    from ..data import sample_session

    names = {}
    for i in range(n):
        sample = samples[i % len(samples)]
        name = f"take{i + 1:02d}"
        shutil.copytree(sample_session(sample), Path(folder) / name, ignore=shutil.ignore_patterns("truth.json"))
        names[name] = sample
    return names


def dask_overhead(client, *, n_round_trip=50, n_mapped=200):
    """(median seconds of one no-op task submitted and gathered alone, seconds per task of ``n_mapped`` no-op
    tasks mapped and gathered together)."""
    trips = []
    for i in range(n_round_trip):
        t0 = time.perf_counter()
        client.submit(_noop, i, pure=False).result()
        trips.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    client.gather(client.map(_noop, range(n_mapped), pure=False))
    return statistics.median(trips), (time.perf_counter() - t0) / n_mapped


def simulate(costs, workers, *, overhead_s=0.0, dispatch_s=0.0):
    """Makespan in seconds of the takes ``costs`` (seconds each, in submission order) list-scheduled onto
    ``workers`` workers: each take starts on the first worker free, no earlier than its turn at the scheduler
    (take i at i * dispatch_s), and costs its seconds plus ``overhead_s``."""
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    free = [0.0] * workers
    end = 0.0
    for i, cost in enumerate(costs):
        start = max(heapq.heappop(free), i * dispatch_s)
        finish = start + cost + overhead_s
        heapq.heappush(free, finish)
        end = max(end, finish)
    return end


def scaling_table(take_costs, *, overhead_s, dispatch_s, workers=WORKERS, sizes=BATCH_SIZES):
    """Rows {workers, per batch size: makespan and speedup over one worker}; a batch of N takes repeats the
    measured takes' costs in turn."""
    rows = []
    for w in workers:
        row = {"workers": w}
        for n in sizes:
            costs = [take_costs[i % len(take_costs)] for i in range(n)]
            one = simulate(costs, 1, overhead_s=overhead_s, dispatch_s=dispatch_s)
            span = simulate(costs, w, overhead_s=overhead_s, dispatch_s=dispatch_s)
            row[str(n)] = {"makespan_s": span, "speedup": one / span}
        rows.append(row)
    return rows


def run(puppet=None, *, takes=8, jobs=2, rounds=3, dask=True, progress=True, within_rounds=5) -> dict:
    """Measure (see the module docstring); returns the report (JSON-ready). ``within_rounds``: rounds of the
    within-one-take benchmark (:mod:`puppetcam.bench.within_take`, the walk sample, workers 1 and ``jobs``);
    0 leaves it out."""
    from ..batch import ProcessExecutor
    from ..pipeline.parallel import cpu_count
    from ..data import sample_session

    if rounds < 2:
        raise ValueError(f"rounds must be at least 2 (the first is cold), got {rounds}")
    load_before = os.getloadavg()[0]  # the machine is shared: say how busy it was
    with tempfile.TemporaryDirectory(prefix="puppetcam-bench-batch-") as tmp:
        tmp = Path(tmp)
        names = make_takes(tmp / "sessions", takes)
        # one executor beside the sequential baseline at a time: an idle LocalCluster still takes CPU (its
        # scheduler, nannies and workers' periodic work), which would be charged to the processes' rounds
        seq, procs, _ = _measure(tmp, ProcessExecutor(jobs), "processes", rounds, progress)
        rows = [_row("sequential", 1, seq, seq), _row("processes", jobs, procs, seq)]
        overhead = None
        if dask:
            from ..batch.dask_executor import DaskExecutor

            seq_dask, on_dask, overhead = _measure(tmp, DaskExecutor("local", jobs=jobs), "dask", rounds, progress,
                                                   after=lambda executor: dask_overhead(executor.client))
            rows.append({**_row("dask", jobs, on_dask, seq_dask),
                         "sequential_median_s": statistics.median(seq_dask["walls"][1:])})
    frames = seq["frames"]
    costs = [statistics.median(seq["per_take"][n]) for n in names]
    report = {
        "config": {"takes": takes, "samples": list(SAMPLES), "jobs": jobs, "rounds": rounds, "frame_sets": frames,
                   "keys": "holds", "cores": cpu_count(), "load_average": [load_before, os.getloadavg()[0]]},
        "rows": rows,
        "take_seconds": {n: c for n, c in zip(names, costs)},
    }
    if overhead is not None:
        trip, dispatch = overhead
        report["dask_overhead"] = {"round_trip_s": trip, "dispatch_s": dispatch}
        report["scaling"] = {"model": "list scheduling in submission order; each take costs its measured sequential "
                                      "seconds plus the no-op round trip; the scheduler starts take i no earlier "
                                      "than i times the mapped no-op interval; a batch of N repeats the measured "
                                      "takes in turn",
                             "rows": scaling_table(costs, overhead_s=trip, dispatch_s=dispatch)}
    if within_rounds:
        from ..model import default_puppet
        from . import within_take

        report["within_take"] = within_take.run(puppet or default_puppet(), sample_session("walk"),
                                                workers_list=(1, jobs), rounds=within_rounds)
    return report


def _measure(tmp, executor, kind, rounds, progress, *, after=None):
    """``rounds`` rounds of the batch in ``tmp``/sessions, each the sequential replay and then ``executor`` (a
    context manager, up from before the first round until after the last); returns the sequential timings, the
    executor's and what ``after`` (called with the entered executor after the rounds) returns, or None."""
    from ..batch import SequentialExecutor

    t0 = time.perf_counter()
    with SequentialExecutor() as sequential, executor as parallel:
        startup = time.perf_counter() - t0
        timings = {"sequential": _timings(0.0), kind: _timings(startup)}
        for r in range(rounds):
            for name, ex in (("sequential", sequential), (kind, parallel)):
                _round(tmp, ex, name, r, rounds, timings[name], progress)
        extra = after(parallel) if after is not None else None
    return timings["sequential"], timings[kind], extra


def _timings(startup):
    return {"startup_s": startup, "walls": [], "take_wall": [], "take_cpu": [], "per_take": {}, "frames": 0}


def _round(tmp, executor, kind, r, rounds, timing, progress):
    """One timed batch of every take on ``executor`` into ``timing``; a failed take stops the benchmark."""
    from ..batch import ReplayOptions, plan_batch, run_batch

    out = tmp / "out" / f"{kind}{r}"
    plan = plan_batch([tmp / "sessions"], out, ReplayOptions())
    t0 = time.perf_counter()
    report = run_batch(plan, executor)
    timing["walls"].append(time.perf_counter() - t0)
    bad = [f"{x.name}: {x.error}" for x in report.results if x.status != "done"]
    if bad:
        raise RuntimeError(f"bench batch: takes failed on {kind}: {'; '.join(bad)}")
    timing["frames"] = sum(x.frames for x in report.results)
    if r > 0:  # the first round is cold
        timing["take_wall"] += [x.seconds for x in report.results]
        timing["take_cpu"] += [x.cpu_seconds for x in report.results]
        for x in report.results:
            timing["per_take"].setdefault(x.name, []).append(x.seconds)
    shutil.rmtree(out)
    if progress:
        print(f"round {r + 1}/{rounds} {kind}: {timing['walls'][-1]:.2f} s", flush=True)


def _row(kind, workers, timing, baseline):
    """The table's row of ``kind``: its warm rounds' median and its speed-up, the median of each round's
    ``baseline`` (sequential, the same round) time over its own."""
    timed = timing["walls"][1:]
    ratios = [s / w for s, w in zip(baseline["walls"][1:], timed)]
    return {"executor": kind, "workers": workers, "startup_s": timing["startup_s"],
            "cold_round_s": timing["walls"][0], "median_s": statistics.median(timed), "rounds_s": timing["walls"],
            "frame_sets_per_s": timing["frames"] / statistics.median(timed), "speedup": statistics.median(ratios),
            "target": TARGETS.get(kind), "take_wall_s": statistics.median(timing["take_wall"]),
            "take_cpu_s": statistics.median(timing["take_cpu"])}


def format_table(report):
    c = report["config"]
    names = {"sequential": "sequential (this process)", "processes": f"local processes ({c['jobs']})",
             "dask": f"Dask LocalCluster ({c['jobs']})"}
    lines = [f"batch of {c['takes']} takes ({' and '.join(c['samples'])} in turn: 2 cameras, 640x480, "
             f"{c['frame_sets']} frame-sets in all), {c['rounds']} rounds of each executor, each round beside a "
             "sequential one, the first cold",
             *([f"{c['cores']} cores, load average {c['load_average'][0]:.1f} before and {c['load_average'][1]:.1f} "
                "after (other jobs share the cores: the ratios are capped by what they leave)"]
               if "load_average" in c else []),
             f"{'executor':<28}{'startup s':>10}{'cold s':>9}{'median s':>10}{'sets/s':>9}{'take s':>8}{'cpu s':>7}"
             f"{'x seq':>8}  target"]
    for r in report["rows"]:
        target = f">= {r['target']:g}x" if r["target"] else ""
        met = "" if not r["target"] else (" met" if r["speedup"] >= r["target"] else " NOT met")
        lines.append(f"{names[r['executor']]:<28}{r['startup_s']:>10.2f}{r['cold_round_s']:>9.2f}{r['median_s']:>10.2f}"
                     f"{r['frame_sets_per_s']:>9.0f}{r.get('take_wall_s', math.nan):>8.2f}"
                     f"{r.get('take_cpu_s', math.nan):>7.2f}{r['speedup']:>7.2f}x  {target}{met}")
    lines.append("(take s, cpu s: a take's median wall time in its worker and its process's CPU time; a wall time well "
                 "above the CPU time means the take waited for a core)")
    for r in report["rows"]:
        if "sequential_median_s" in r:  # its own baseline, measured in its own rounds
            lines.append(f"({names[r['executor']]}: x seq over the sequential rounds beside its own, median "
                         f"{r['sequential_median_s']:.2f} s)")
    costs = list(report["take_seconds"].values())
    lines.append(f"per take (sequential, median of the warm rounds): {min(costs):.2f}-{max(costs):.2f} s")
    if "dask_overhead" in report:
        o = report["dask_overhead"]
        lines.append(f"Dask per task: {o['round_trip_s'] * 1e3:.1f} ms submit+gather of a no-op alone, "
                     f"{o['dispatch_s'] * 1e3:.2f} ms each when mapped")
        sizes = [k for k in report["scaling"]["rows"][0] if k != "workers"]
        lines.append("simulated (" + report["scaling"]["model"] + "):")
        lines.append(f"{'workers':>8}" + "".join(f"{n + ' takes: s, x':>22}" for n in sizes))
        for row in report["scaling"]["rows"]:
            lines.append(f"{row['workers']:>8}" + "".join(
                f"{row[n]['makespan_s']:>14.2f}{row[n]['speedup']:>7.1f}x" for n in sizes))
    if "within_take" in report:
        from . import within_take

        lines += ["", f"within one take (replay --workers; target >= {WITHIN_TAKE_TARGET:g}x with 2 workers on "
                      "2 cores):", within_take.format_table(report["within_take"])]
    return "\n".join(lines)
