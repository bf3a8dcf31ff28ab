"""Not a test: measures how damaged videos replay (how long, how many sets and frames), for the figures in a report.

usage: python tests/capture/measure_damage.py [--paced] [--per-kind 8] [--size 640x480]

Each damaged copy of a 90-frame, 30 fps MJPG video (random bytes over the header, early, middle and late frames,
truncations, a zeroed header) is replayed twice: next to the whole video in a MultiCapture, and as camera 1 of
a recorded session through open_session. --paced reads at the video's rate (a set is taken no earlier than
its time), as a viewer plays it. Prints one line per replay and a summary: the longest replay against the
video's length, sets and frames against the container's count.
"""

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from puppetcam.capture import (CaptureError, MemorySource, MultiCapture, SessionWriter, VideoFileSource,  # noqa: E402
                               open_session, record, source_from_spec)
from video_helpers import damaged_variants, numbered_image, write_video  # noqa: E402

N, FPS = 90, 30.0


def replay(multi, paced):
    t0 = time.monotonic()
    sets = fell_out = 0
    indices = set()  # distinct frames of the damaged camera (a slower rate gives one frame to several sets)
    try:
        with multi:
            while True:
                if paced:
                    delay = t0 + sets / FPS - time.monotonic()
                    if delay > 0:
                        time.sleep(delay)
                frameset = multi.read()
                if frameset is None:
                    break
                sets += 1
                frame = frameset.frames[-1]  # the damaged camera comes last in both kinds of replay
                if frame is not None:
                    indices.add(frame.index)
                fell_out += bool(frameset.fell_out)
                if sets > 100 * N:
                    break
    except CaptureError as exc:
        return time.monotonic() - t0, sets, len(indices), fell_out, f"error: {exc.reason}"
    return time.monotonic() - t0, sets, len(indices), fell_out, ""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--paced", action="store_true")
    ap.add_argument("--per-kind", type=int, default=8)
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--seed", type=int, default=5)
    args = ap.parse_args()
    size = tuple(int(v) for v in args.size.split("x"))
    rng = np.random.default_rng(args.seed)
    noise = rng.integers(0, 255, (size[1] // 2, size[0], 3), dtype=np.uint8)

    def render(i):
        image = numbered_image(i, size)
        image[size[1] // 2:] = noise
        return image

    root = Path(tempfile.mkdtemp(prefix="damage-"))
    try:
        good = root / "good.avi"
        cams = [MemorySource(render=render, n_frames=N, camera_id=f"cam{i}") for i in range(2)]
        with MultiCapture(cams) as multi, SessionWriter(root / "session", multi.properties(), fps=FPS) as writer:
            record(multi, writer)
        shutil.copyfile(root / "session" / "cam0.avi", good)
        variants = damaged_variants(good.read_bytes(), rng, per_kind=args.per_kind)
        length = N / FPS
        worst, rows = 0.0, []
        for k, (label, data) in enumerate(variants):
            bad = root / f"bad{k}.avi"
            bad.write_bytes(data)
            lock = MultiCapture([VideoFileSource(good, camera_id="good"), source_from_spec(bad, camera_id="bad")],
                                allow_missing=True)
            session = root / f"s{k}"
            shutil.copytree(root / "session", session)
            shutil.copyfile(bad, session / "cam1.avi")
            for path, multi in (("lockstep", lock), ("session", open_session(session))):
                wall, sets, frames, fell, note = replay(multi, args.paced)
                worst = max(worst, wall / length)
                rows.append((wall, sets, frames))
                print(f"{k:3d} {label:24s} {path:8s} {wall:6.2f} s ({wall / length:4.2f} x) sets {sets:3d} "
                      f"bad-camera frames {frames:3d} fell out {fell:3d} {note}", flush=True)
            shutil.rmtree(session)
        print(f"{len(variants)} damaged videos x 2 replays ({'paced' if args.paced else 'unpaced'}, {size[0]}x"
              f"{size[1]}, {N} frames, {length:.1f} s): longest {worst:.2f} x the video's length, "
              f"most sets {max(r[1] for r in rows)}, most frames of the damaged camera {max(r[2] for r in rows)} "
              f"(container: {N}), total {sum(r[0] for r in rows):.1f} s")
    finally:
        shutil.rmtree(root)


if __name__ == "__main__":
    main()
