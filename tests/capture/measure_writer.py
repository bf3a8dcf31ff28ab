"""Not a test: what a SessionWriter costs per frame-set (two 640x480 cameras from memory), and what appending a
line to a timestamp file costs, for a report's figures.

usage: python tests/capture/measure_writer.py [--sets 600] [--repeats 3]

Runs on any version of puppetcam (the timestamp-file figure only where it exists), so the same command
compares two checkouts.
"""

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from puppetcam.capture import MemorySource, MultiCapture, SessionWriter


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sets", type=int, default=600)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    blocky = [np.ascontiguousarray(np.repeat(np.repeat(rng.integers(0, 255, (60, 80, 3), dtype=np.uint8), 8, 0), 8, 1))
              for _ in range(8)]
    cams = [MemorySource(render=lambda i: blocky[i % 8], n_frames=args.sets, camera_id=f"cam{c}") for c in range(2)]
    with MultiCapture(cams) as multi:
        props = multi.properties()
        sets = list(multi)
    for codec in ("mjpg", "ffv1"):
        best = best_write = float("inf")
        for _ in range(args.repeats):
            tmp = Path(tempfile.mkdtemp())
            try:
                t0 = time.perf_counter()
                with SessionWriter(tmp / "s", props, fps=30.0, codec=codec) as writer:
                    for frameset in sets:
                        writer.write(frameset)
                    t_write = time.perf_counter() - t0
                best, best_write = min(best, time.perf_counter() - t0), min(best_write, t_write)
            finally:
                shutil.rmtree(tmp)
        print(f"{codec}: {1e3 * best / args.sets:.3f} ms per set with the close, {1e3 * best_write / args.sets:.3f} ms "
              f"in write() (best of {args.repeats})")
    try:
        from puppetcam.capture.recovery import TimestampLog
    except ImportError:
        return
    tmp = Path(tempfile.mkdtemp())
    try:
        log = TimestampLog(tmp / "cam0.timestamps.tsv")
        n = 20000
        t0 = time.perf_counter()
        for k in range(n):
            log.append(k, k / 30.0)
        t = time.perf_counter() - t0
        log.close()
        print(f"timestamp file: {1e6 * t / n:.2f} us per appended and flushed line")
    finally:
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
