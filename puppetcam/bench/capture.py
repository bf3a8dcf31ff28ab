"""Capture benchmark: how fast two 640x480 videos decode in lockstep, what a capture thread costs, and how
fast a session is written.

Measured on videos this module writes itself (webcam-like frames: a gradient, noise and a moving block, MJPG
at OpenCV's default quality or FFV1), in one process, best of ``repeats`` runs:

  decode_one          one file read with a bare cv2.VideoCapture loop (the floor)
  lockstep_sync       MultiCapture over the two files, no threads (the default for files)
  lockstep_threaded   MultiCapture with a capture thread per file (the default for cameras)
  thread_overhead     per set, threaded minus unthreaded MultiCapture over in-memory frames (no decoding):
                      the cost of handing each frame through a capture thread
  write_session       SessionWriter encoding both cameras (MJPG and FFV1)

Run: ``puppetcam bench capture [--json FILE]``.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from ..capture import MemorySource, MultiCapture, SessionWriter, VideoFileSource, record


@dataclass(frozen=True)
class CaptureBenchConfig:
    frames: int = 300
    width: int = 640
    height: int = 480
    fps: float = 30.0
    codec: str = "MJPG"
    repeats: int = 3
    seed: int = 0


def _frames(config):
    rng = np.random.default_rng(config.seed)
    w, h = config.width, config.height
    base = np.zeros((h, w, 3), np.uint8)
    base[..., 0] = np.linspace(40, 200, w)[None, :]
    base[..., 1] = np.linspace(60, 180, h)[:, None]
    base[..., 2] = 120
    noise = rng.normal(0, 6, (h, w, 3))
    out = []
    for i in range(config.frames):
        img = np.clip(base + noise, 0, 255).astype(np.uint8)
        x = (i * 7) % (w - 80)
        img[h // 3: h // 3 + 80, x:x + 80] = (30, 30, 220)  # a red "marker" moving across
        out.append(img)
    return out


def _write(path, frames, config, fourcc):
    writer = cv2.VideoWriter(str(path), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*fourcc), config.fps,
                             (config.width, config.height))
    if not writer.isOpened():
        raise OSError(f"{path}: cannot write {fourcc}")
    for f in frames:
        writer.write(f)
    writer.release()
    return path


def _best(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        n = fn()
        times.append(time.perf_counter() - t0)
    return min(times), n


def _decode_one(path):
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    return n


def _lockstep(paths, threaded):
    sources = [VideoFileSource(p, camera_id=f"cam{i}") for i, p in enumerate(paths)]
    with MultiCapture(sources, threaded=threaded) as multi:
        return sum(1 for s in multi if s.present == len(paths))


def _memory(frames, threaded):
    sources = [MemorySource(frames, camera_id=f"cam{i}") for i in range(2)]
    with MultiCapture(sources, threaded=threaded) as multi:
        return sum(1 for _ in multi)


def _session(frames, folder, codec):
    sources = [MemorySource(frames, camera_id=f"cam{i}") for i in range(2)]
    with MultiCapture(sources) as multi:
        with SessionWriter(folder, multi.properties(), fps=30.0, codec=codec, overwrite=True) as writer:
            return record(multi, writer)


def run(config=CaptureBenchConfig(), *, workdir=None):
    """Run the benchmark; returns a JSON-ready report dict."""
    frames = _frames(config)
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        tmp = Path(tmp)
        paths = [_write(tmp / f"cam{i}.avi", frames, config, config.codec) for i in range(2)]
        mb = sum(p.stat().st_size for p in paths) / 2 / 1e6
        t_one, n_one = _best(lambda: _decode_one(paths[0]), config.repeats)
        t_sync, n_sync = _best(lambda: _lockstep(paths, False), config.repeats)
        t_thr, n_thr = _best(lambda: _lockstep(paths, True), config.repeats)
        t_msync, n_m = _best(lambda: _memory(frames, False), config.repeats)
        t_mthr, _ = _best(lambda: _memory(frames, True), config.repeats)
        writes = {}
        for codec in ("mjpg", "ffv1"):
            t_w, n_w = _best(lambda codec=codec: _session(frames, tmp / f"session_{codec}", codec), 1)
            writes[codec] = {"sets_per_s": n_w / t_w, "frames_per_s": 2 * n_w / t_w}
    report = {
        "config": asdict(config),
        "file_mb_per_camera": mb,
        "decode_one": {"frames_per_s": n_one / t_one},
        "lockstep_sync": {"sets_per_s": n_sync / t_sync, "frames_per_s": 2 * n_sync / t_sync},
        "lockstep_threaded": {"sets_per_s": n_thr / t_thr, "frames_per_s": 2 * n_thr / t_thr},
        "memory_sync_us_per_set": 1e6 * t_msync / n_m,
        "memory_threaded_us_per_set": 1e6 * t_mthr / n_m,
        "thread_overhead_us_per_set": 1e6 * (t_mthr - t_msync) / n_m,
        "write_session": writes,
        "cv2_version": cv2.__version__,
        "cv2_threads": cv2.getNumThreads(),
    }
    return report


def format_table(report):
    c = report["config"]
    lines = [
        f"two {c['width']}x{c['height']} {c['codec']} videos, {c['frames']} frames each "
        f"({report['file_mb_per_camera']:.1f} MB per file), best of {c['repeats']}",
        f"  one file, bare cv2 loop        {report['decode_one']['frames_per_s']:8.0f} frames/s",
        f"  lockstep, no threads           {report['lockstep_sync']['sets_per_s']:8.0f} sets/s "
        f"({report['lockstep_sync']['frames_per_s']:.0f} frames/s)",
        f"  lockstep, a thread per camera  {report['lockstep_threaded']['sets_per_s']:8.0f} sets/s "
        f"({report['lockstep_threaded']['frames_per_s']:.0f} frames/s)",
        f"  capture thread overhead        {report['thread_overhead_us_per_set']:8.0f} us per set of 2 "
        f"(in-memory frames: {report['memory_sync_us_per_set']:.0f} us unthreaded, "
        f"{report['memory_threaded_us_per_set']:.0f} us threaded)",
    ]
    for codec, w in report["write_session"].items():
        lines.append(f"  write session, {codec:<5}          {w['sets_per_s']:8.0f} sets/s "
                     f"({w['frames_per_s']:.0f} frames/s)")
    return "\n".join(lines)
