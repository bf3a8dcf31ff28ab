"""Measure how puppetcam's file readers take mutated files: a figure for each format, not a test.

    python tests/fuzz/measure_readers.py [-n 400] [--formats puppet,calibration] [--loads 10000]

Makes ``n`` mutated files per format (two thirds structure-aware, one third byte-level; seeded, so every run
and every checkout gets the same files), loads each in a forked child (an abort or a hang is counted, not
fatal) and prints, per format, how many loaded, how many were refused with a FileFormatError naming the file on
one line, and the faults: exceptions of other types, messages not naming the file, values accepted although
invalid, aborted or hung children. ``--loads`` then loads mutated calibration files that many times in one
process (in a subprocess, whose return code shows an abort). Run it with ``PYTHONPATH`` pointing at another
checkout to measure that one's readers.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from fuzz_formats import FORMATS, mutated, outcome  # noqa: E402

TIMEOUT_S = 60


def _in_child(fmt, path, puppet):
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: load, report, leave without cleanup
        os.close(read)
        signal.alarm(TIMEOUT_S)
        try:
            result = outcome(fmt, path, puppet)
        except BaseException as exc:  # noqa: BLE001
            result = ("fault", f"{type(exc).__name__} in the harness: {exc}")
        os.write(write, json.dumps(result).encode())
        os._exit(0)
    os.close(write)
    chunks = []
    while chunk := os.read(read, 65536):
        chunks.append(chunk)
    os.close(read)
    _, status = os.waitpid(pid, 0)
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        return ("fault", "hung (killed after {TIMEOUT_S} s)" if sig == signal.SIGALRM
                else f"process killed by {signal.Signals(sig).name}")
    return tuple(json.loads(b"".join(chunks))) if chunks else ("fault", "no result")


def measure(names, n):
    from puppetcam.model import default_puppet

    puppet = default_puppet()
    table = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name in names:
            fmt = FORMATS[name]
            folder = tmp / name
            folder.mkdir()
            seeds = fmt.seeds(folder, puppet)
            path = folder / fmt.filename
            counts, faults, examples, details = collections.Counter(), collections.Counter(), {}, []
            t0 = time.perf_counter()
            for i in range(n):
                rnd = random.Random(f"{name}-{i}")
                path.write_bytes(mutated(fmt, rnd.choice(seeds), rnd, structure=i % 3 != 2))
                kind, detail = _in_child(fmt, path, puppet)
                details.append((i, kind, detail))
                counts[kind] += 1
                if kind == "fault":
                    key = detail.split(":")[0]
                    faults[key] += 1
                    examples.setdefault(key, detail)
            table[name] = {"files": n, **counts, "faults_by_kind": dict(faults), "examples": examples,
                           "seconds": round(time.perf_counter() - t0, 1), "outcomes": details}
            print(f"{name:<12} {n:5d} files: {counts['ok']:4d} loaded, {counts['refused']:4d} refused, "
                  f"{counts['fault']:4d} faults {dict(faults)}", flush=True)
    return table


LOADS_CHILD = r"""
import random, sys, collections
sys.path.insert(0, sys.argv[1])
from fuzz_formats import FORMATS, mutated
from puppetcam import FileFormatError
from puppetcam.calibration.yaml_io import load_calibration
import tempfile, pathlib
fmt = FORMATS["calibration"]
loads, files = int(sys.argv[2]), 200
tmp = pathlib.Path(tempfile.mkdtemp())
seeds = fmt.seeds(tmp, None)
paths = []
for i in range(files):
    rnd = random.Random(f"loads-{i}")
    p = tmp / f"m{i}.yaml"
    p.write_bytes(mutated(fmt, rnd.choice(seeds), rnd, structure=i % 3 != 2))
    paths.append(p)
counts = collections.Counter()
for k in range(loads):
    try:
        load_calibration(paths[k % files])
        counts["ok"] += 1
    except FileFormatError:
        counts["refused"] += 1
    except Exception as exc:
        counts[type(exc).__name__] += 1
    if (k + 1) % 100 == 0:
        print(f"loads done: {k + 1}", flush=True)
print(dict(counts), flush=True)
"""


def many_loads(loads):
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", LOADS_CHILD, str(HERE), str(loads)], capture_output=True, text=True)
    lines = out.stdout.strip().splitlines() or [""]
    tail = lines[-1] if out.returncode == 0 else f"aborted after {lines[-1]}"
    err = " ".join(out.stderr.strip().splitlines()[-2:])
    print(f"{loads} loads of mutated calibration files in one process: return code {out.returncode} "
          f"({time.perf_counter() - t0:.0f} s) {tail} {err[:200]}")
    return {"loads": loads, "returncode": out.returncode, "counts": tail, "stderr_tail": err[:400]}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-n", type=int, default=400, help="mutated files per format")
    parser.add_argument("--formats", default=",".join(FORMATS), help="comma-separated formats")
    parser.add_argument("--loads", type=int, default=0, help="then load calibration files this often in one process")
    parser.add_argument("--json", help="write the figures here")
    args = parser.parse_args(argv)
    import puppetcam

    print(f"puppetcam from {Path(puppetcam.__file__).parent}")
    report = {"tables": measure(args.formats.split(","), args.n)}
    if args.loads:
        report["many_loads"] = many_loads(args.loads)
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
