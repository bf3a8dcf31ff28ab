"""Child process for the interruption tests: records two endless cameras into a session until a signal.

usage: python record_child.py SESSION_DIR live|fast|small [PROGRESS_FILE]
  live  : two paced 60 fps cameras, stopped by Ctrl-C through stop_on_interrupt (exits 0 when the session is
          closed and prints "closed")
  fast  : frames as fast as they encode, 640x480, for the kill -9 tests
  small : frames as fast as they encode, 160x120 (many frames fit in the encoder's output buffer)
PROGRESS_FILE, when given, grows by one byte per set handed to the writer (flushed at once), so a test can
tell how many sets were captured when the process was killed.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402

from puppetcam.capture import MemorySource, MultiCapture, SessionWriter, record, stop_on_interrupt  # noqa: E402
from video_helpers import numbered_image  # noqa: E402


def main():
    out, mode = sys.argv[1], sys.argv[2]
    progress = open(sys.argv[3], "wb", buffering=0) if len(sys.argv) > 3 else None  # noqa: SIM115
    if mode == "live":
        cams = [MemorySource(render=numbered_image, live=True, pace=True, fps=60.0, camera_id=f"cam{i}")
                for i in range(2)]
    else:
        w, h = (640, 480) if mode == "fast" else (160, 120)
        rng = np.random.default_rng(0)
        noise = rng.integers(0, 255, (h // 2, w, 3), dtype=np.uint8)

        def render(i):
            image = numbered_image(i, (w, h))
            image[h // 2:] = noise
            return image

        cams = [MemorySource(render=render, camera_id=f"cam{i}") for i in range(2)]
    multi = MultiCapture(cams)
    with multi:
        writer = SessionWriter(out, multi.properties(), fps=60.0, flush_interval_s=0.2)
        with stop_on_interrupt() as stop, writer:
            print("recording", flush=True)
            record(multi, writer, stop=stop, on_set=(lambda s: progress.write(b".")) if progress else None)
    print("closed", flush=True)


if __name__ == "__main__":
    main()
