"""``puppetcam bench stream``: the live pose stream from puppetcam's publisher into the Blender add-on.

The solved frames are the bundled ``walk`` session's (replayed once, 86 FrameFits, streamed over and over). A
publisher in this process streams them to the add-on running in real Blender (``bpy``, Blender as a Python module,
in a subprocess: :mod:`puppetcam.bench.stream_blender`), which builds the puppet's armature from the hello and
poses it. bpy as a module has no event loop, so the subprocess does what Blender's loop does with the add-on's
timer: calls it, waits its interval (``live.TIMER_INTERVAL_S``), again. Two phases:

- **60 poses/s** for ``--seconds``: per frame, the publisher's cost in the solver's thread (the wall time of
  ``publish_frame``: queue and wake the sender), median and p95 in us; the sender thread's cost per message
  (building and encoding, which does not hold up the solver but shares the cores) from its own counter; the
  end-to-end latency from the frame handed to the publisher (its stamp, ``time.time()``) to its pose applied to
  the armature in bpy (the add-on's ``time.time()`` after posing; same machine, same clock), median and p95 ms;
  drops: frames the publisher dropped plus frames that never reached the add-on's client; apart from them,
  poses delivered but superseded (a newer one arrived before the add-on's next timer call, which applies only
  the newest, so a slow Blender never falls behind the puppet).
- **``--fast-rate`` poses/s** (500) for ``--fast-seconds``: poses published, delivered to the add-on's client and
  applied per second, and the publisher's drops (a frame-set every 2 ms, beyond any webcam and near the solver's
  own ceiling). The add-on applies only the newest pose at each timer call, so
  "applied" is bounded by the timer's rate, "delivered" by the stream.
"""

from __future__ import annotations

import json
import math
import subprocess
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np

TARGETS = {"publish_us_median": ("<=", 50.0), "latency_ms_median": ("<=", 20.0), "drops_at_60": ("<=", 0)}


def _fits(puppet):
    from ..data import sample_session
    from ..pipeline import replay
    fits = []
    replay(sample_session("walk"), puppet, keys="nth", nth=1000, on_frame=lambda fit, images, cams: fits.append(fit))
    return [f for f in fits if not f.failed]


def _percentiles(values, scale):
    a = np.asarray(values, dtype=float) * scale
    if a.size == 0:
        return math.nan, math.nan
    return float(np.median(a)), float(np.percentile(a, 95))


def run(puppet, *, seconds=10.0, rate_hz=60.0, fast_seconds=3.0, fast_rate_hz=500.0, python=None):
    """The report (a dict; :func:`format_table` prints it). ``python``: the interpreter with bpy (default:
    :func:`puppetcam.stream.addon.bpy_python`)."""
    from ..stream import Publisher
    from ..stream.addon import build_addon_zip, bpy_python

    python = python or bpy_python()
    if python is None:
        raise RuntimeError("no Python with bpy (Blender as a module) found: python3 -m venv .venv-blender && "
                           ".venv-blender/bin/pip install -e '.[blender]', or give --python")

    fits = _fits(puppet)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        with zipfile.ZipFile(build_addon_zip(tmp / "addon.zip")) as z:
            z.extractall(tmp / "addon" / "puppetcam_live")
        out = tmp / "blender.json"
        with Publisher(puppet, port=0, source="puppetcam bench stream") as pub:
            cfg = {"addon_path": str(tmp / "addon"), "port": pub.port, "out": str(out),
                   "timeout_s": seconds + fast_seconds + 120}
            (tmp / "cfg.json").write_text(json.dumps(cfg))
            # (run as a file: the Blender Python need not have puppetcam)
            proc = subprocess.Popen([python, str(Path(__file__).with_name("stream_blender.py")),
                                     str(tmp / "cfg.json")], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                    text=True)
            if not pub.wait_for_clients(1, 120):
                proc.kill()
                raise RuntimeError("Blender (bpy) did not connect within 120 s: is bpy installed "
                                   f"(pip install -e '.[blender]')? It said:\n{proc.communicate()[0][-2000:]}")
            time.sleep(1.5)  # the hello builds the armature
            # phase 1: 60 poses/s
            n60 = int(round(seconds * rate_hz))
            cost = []
            period = 1.0 / rate_hz
            t_next = time.perf_counter()
            first_seq = pub.stats.published
            for i in range(n60):
                t0 = time.perf_counter()
                pub.publish_frame(fits[i % len(fits)])
                cost.append(time.perf_counter() - t0)
                t_next += period
                delay = t_next - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
            time.sleep(0.3)
            s60 = pub.stats
            # phase 2: fast_rate_hz, far above any camera (the solver's own ceiling is some 1000 frames/s)
            t0 = time.perf_counter()
            n_fast = 0
            t_next = t0
            while time.perf_counter() - t0 < fast_seconds:
                pub.publish_frame(fits[n_fast % len(fits)])
                n_fast += 1
                t_next += 1.0 / fast_rate_hz
                delay = t_next - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
            fast_dt = time.perf_counter() - t0
            time.sleep(0.5)
            s_end = pub.stats
        text = proc.communicate(timeout=120)[0]
        if not out.is_file():
            raise RuntimeError(f"the Blender side wrote no report (exit {proc.returncode}):\n{text[-3000:]}")
        bl = json.loads(out.read_text())
    lat = [(seq, stamp, applied) for seq, stamp, applied in bl["latencies"]]
    seq60 = range(first_seq, first_seq + n60)
    in60 = [(a - s) for q, s, a in lat if q in seq60]
    delivered60 = sum(1 for q in bl["received_seqs"] if q in seq60)
    fast = [q for q, _, _ in lat if q >= first_seq + n60]
    lat_med, lat_p95 = _percentiles(in60, 1e3)
    pub_med, pub_p95 = _percentiles(cost, 1e6)
    sent60 = s60.sent_poses
    encode_us = s60.encode_s / max(sent60, 1) * 1e6
    applied60 = len(in60)
    fast_delivered = s_end.sent_poses - s60.sent_poses
    tick_med, tick_p95 = _percentiles(bl["tick_s"], 1e3)
    return {
        "blender": bl["blender"], "timer_interval_ms": bl["timer_interval_s"] * 1e3, "rate_hz": rate_hz,
        "seconds": seconds, "frames_at_60": n60,
        "publish_us_median": pub_med, "publish_us_p95": pub_p95, "sender_encode_us_per_pose": encode_us,
        "latency_ms_median": lat_med, "latency_ms_p95": lat_p95, "latency_ms_max": max(in60) * 1e3 if in60 else None,
        "applied_at_60": applied60, "publisher_drops_at_60": s60.dropped_frames + s60.dropped_poses,
        "delivered_at_60": delivered60,
        # lost: dropped by the publisher or never reaching the add-on's client
        "drops_at_60": (s60.dropped_frames + s60.dropped_poses) + (n60 - delivered60),
        # delivered, but a newer pose came before the add-on's next timer call, so this one was never shown
        "superseded_at_60": delivered60 - applied60,
        "apply_ms_median": tick_med, "apply_ms_p95": tick_p95,
        "fast_seconds": fast_dt, "fast_rate_hz": fast_rate_hz, "fast_published_per_s": n_fast / fast_dt,
        "fast_delivered_per_s": fast_delivered / fast_dt, "fast_applied_per_s": len(fast) / fast_dt,
        "fast_publisher_drops": (s_end.dropped_frames - s60.dropped_frames) + (s_end.dropped_poses - s60.dropped_poses),
        "malformed": bl["malformed"],
    }


def format_table(report):
    r = report
    rows = [
        ("publisher cost per frame (solver thread)", f"{r['publish_us_median']:.1f} us median, "
                                                     f"{r['publish_us_p95']:.1f} us p95", "<= 50 us"),
        ("sender thread per pose (build + encode)", f"{r['sender_encode_us_per_pose']:.0f} us", ""),
        ("latency solved -> applied in bpy", f"{r['latency_ms_median']:.2f} ms median, {r['latency_ms_p95']:.2f} ms "
                                             f"p95", "<= 20 ms median"),
        ("applying a pose in bpy (timer call)", f"{r['apply_ms_median']:.2f} ms median, {r['apply_ms_p95']:.2f} ms "
                                                f"p95", ""),
        (f"drops at {r['rate_hz']:g} poses/s", f"{r['drops_at_60']} of {r['frames_at_60']} (publisher "
                                               f"{r['publisher_drops_at_60']}, not delivered "
                                               f"{r['frames_at_60'] - r['delivered_at_60']})", "0"),
        ("  delivered but superseded before shown", f"{r['superseded_at_60']} (a newer pose came within one timer "
                                                   f"interval)", ""),
        (f"at {r['fast_rate_hz']:g}/s: published / delivered / applied", f"{r['fast_published_per_s']:.0f} / "
                                                      f"{r['fast_delivered_per_s']:.0f} / "
                                                      f"{r['fast_applied_per_s']:.0f} poses/s, publisher drops "
                                                      f"{r['fast_publisher_drops']}", ""),
    ]
    width = max(len(a) for a, _, _ in rows)
    lines = [f"Blender {r['blender']} (bpy), add-on timer every {r['timer_interval_ms']:g} ms, "
             f"{r['frames_at_60']} frames at {r['rate_hz']:g}/s"]
    lines += [f"{a:<{width}}  {b:<52}  {('target ' + c) if c else ''}" for a, b, c in rows]
    return "\n".join(lines)
