"""Not a test: kills a recording with SIGKILL at several moments and measures what replays, for a report's figures.

usage: python tests/capture/measure_kills.py [--kills 20] [--mode fast|small]

Each run starts record_child.py (two cameras at 640x480, or 160x120 with --mode small, as fast as they encode),
kills it with SIGKILL 0 to 4.5 s after it starts recording, then loads and replays the session. Frames on disk
are counted twice, independently of the recovery code: what OpenCV decodes from each video in order (the frame
the kill cut in half included), and the complete frame chunks. Prints a line per kill and a summary.
"""

import argparse
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from puppetcam.capture import load_session, open_session  # noqa: E402
from puppetcam.capture.avi import count_avi_frames  # noqa: E402
from video_helpers import frame_number  # noqa: E402

DELAYS = [0.0, 0.05, 0.15, 0.3, 0.5, 0.8, 1.2, 2.0, 3.0, 4.5]
FPS = 60.0  # the rate record_child.py records at


def decodable(path):
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    n = 0
    while cap.isOpened() and cap.read()[0]:
        n += 1
    cap.release()
    return n


def one_kill(root, k, delay, mode):
    take, progress = root / f"k{k}", root / f"k{k}.progress"
    proc = subprocess.Popen([sys.executable, str(HERE / "record_child.py"), str(take), mode, str(progress)],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    proc.stdout.readline()
    time.sleep(delay)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    row = {"delay": delay, "captured": progress.stat().st_size}
    row["decodable"] = {c: decodable(take / f"{c}.avi") for c in ("cam0", "cam1")}
    row["whole"] = {c: count_avi_frames(take / f"{c}.avi") or 0 for c in ("cam0", "cam1")}
    try:
        t0 = time.perf_counter()
        session = load_session(take)
        row["load_s"] = time.perf_counter() - t0
        got = {"cam0": [], "cam1": []}
        with open_session(take) as replay:
            for frameset in replay:
                for cid in got:
                    frame = frameset[cid]
                    if frame is not None:
                        got[cid].append((frame.timestamp_s, frame_number(frame.image), frameset.index))
        row.update(opened=True, recovered=session.recovered, replayed={c: len(v) for c, v in got.items()},
                   monotonic=all(b[0] > a[0] for v in got.values() for a, b in zip(v, v[1:])),
                   right_frames=all(shown == s % 1024 for v in got.values() for _, shown, s in v))
    except Exception as exc:  # noqa: BLE001 - a measurement: count it and go on
        row.update(opened=False, error=f"{type(exc).__name__}: {exc}", replayed={}, monotonic=False,
                   right_frames=False)
    return row


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--kills", type=int, default=20)
    ap.add_argument("--mode", choices=["fast", "small"], default="fast")
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp(prefix="kills-"))
    rows = []
    try:
        for k in range(args.kills):
            rows.append(one_kill(root, k, DELAYS[k % len(DELAYS)], args.mode))
            print(rows[-1], flush=True)
    finally:
        shutil.rmtree(root)
    dec = sum(sum(r["decodable"].values()) for r in rows)
    whole = sum(sum(r["whole"].values()) for r in rows)
    rep = sum(sum(r["replayed"].values()) for r in rows)
    cap = sum(2 * r["captured"] for r in rows)
    lost_s = max((2 * r["captured"] - sum(r["replayed"].values())) / 2 / FPS for r in rows)
    print(f"{len(rows)} kills ({args.mode}): {sum(not r['opened'] for r in rows)} failed to open, "
          f"{sum(not r['monotonic'] for r in rows)} with timestamps not increasing, "
          f"{sum(not r['right_frames'] for r in rows)} with a frame in the wrong set; frames on disk: {dec} decodable "
          f"({whole} whole), replayed {rep} = {100 * rep / max(1, dec):.1f} % of the decodable, "
          f"{100 * rep / max(1, whole):.1f} % of the whole; captured {cap}, so {cap - rep} lost with the process "
          f"(at most {lost_s:.2f} s per camera); slowest load {max(r.get('load_s', 0) for r in rows):.3f} s")


if __name__ == "__main__":
    main()
