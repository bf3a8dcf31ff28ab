"""Several cameras read in lockstep, surviving cameras that fail.

:class:`MultiCapture` reads one :class:`FrameSet` (one frame per camera, or None where a camera has none) per
:meth:`~MultiCapture.read`.

- **Live cameras** (threaded, the default when any source is a device): each camera has its own capture
  thread. A read triggers every thread at once; each grabs its next frame (timestamped straight after the
  grab) and then decodes it, so no camera's decoding delays another's grab, and a slow or stalled camera
  never blocks the others or the caller for more than ``timeout_s``. The spread of the grab times is the
  set's measured skew; gaps in a camera's timestamps longer than 1.5 frame periods count as dropped frames.
- **Files** (synchronous by default): set ``n`` takes from each camera the frame at time
  ``n / fps + offsets_s[camera]`` of its own file (plain frame ``n`` when the rates agree and there is no
  offset), so recordings that did not start together can be lined up. A camera whose file has ended gives
  None while the others go on; the capture ends when every camera has ended (or the first one, with
  ``stop_at_first_end``).

A camera that fails (raises, stalls past ``timeout_s``, delivers an empty or resized frame) is marked
disconnected with the reason and left out; capture continues with the others and reopens the lost camera
every ``retry_interval_s`` (a reopened file is positioned at the current set). After ``max_retries`` failed
reopens in a row, or ``max_reconnects`` reconnects in all, it is given up ("lost"). Frames already delivered
are never touched again.

Reading files always ends: a file camera's position only moves forward (a reopened file resumes after the last
frame it delivered and never repeats one), no set asks a file for a frame past its frame count, and the
sources themselves stop at a frame bound (see :mod:`puppetcam.capture.video`). A frame a file does not hold
(damaged and skipped by the source, or cut off by a truncation) leaves that camera out of the set.

**Which sets a camera fell out of**: ``FrameSet.missing[i]`` is True when camera ``i`` should have had a frame in
the set and has none (a fault, a stall, a damaged or truncated file, a lost camera); ``FrameSet.fell_out`` names
those cameras, and ``CameraStatus.missing`` counts such sets. A None frame with ``missing`` False is not a
fault: the camera's file had ended at its full length, or had not started yet (an offset, a gap in a session).
"""

from __future__ import annotations

import logging
import math
import queue
import threading
import time
from dataclasses import dataclass

from .channel import OPENED, TIMEOUT, Channel, Fault, Job
from .frames import Frame
from .source import CaptureError, FrameSource, Stream

logger = logging.getLogger(__name__)

STATES = ("ok", "disconnected", "lost", "ended")


@dataclass(frozen=True)
class CameraStatus:
    """How one camera is doing.

    state : ``"ok"``, ``"disconnected"`` (failed, will be retried), ``"lost"`` (given up after max_retries) or
        ``"ended"`` (its file has no more frames). reason : why, "" when ok.
    frames : frames delivered. missing : sets in which it should have had a frame but had none (it fell out).
    dropped : frames a live camera produced that were not captured (from gaps in its timestamps).
    reconnects : successful reopens after a fault.
    damaged : of the ``missing`` sets, those whose frame the camera's file does not hold (skipped as damaged by
        the source, or past the point where a truncated file ends).
    """

    camera_id: str
    state: str
    reason: str
    frames: int
    missing: int
    dropped: int
    reconnects: int
    damaged: int = 0


@dataclass(frozen=True)
class FrameSet:
    """One lockstep read: ``frames[i]`` is camera ``camera_ids[i]``'s Frame, or None.

    index : set number from 0. skew_s : spread (max - min) of the frames' timestamps after the per-camera
    offsets, NaN with fewer than two frames. status : the cameras' CameraStatus after this read.
    missing : ``missing[i]`` is True when camera ``i`` should have had a frame in this set and has none (it fell
        out: a fault, a stall, a damaged or truncated file, a lost camera); () when not known (a FrameSet made
        by hand).
    """

    index: int
    camera_ids: tuple
    frames: tuple
    skew_s: float
    status: tuple
    missing: tuple = ()

    def __getitem__(self, camera_id):
        try:
            return self.frames[self.camera_ids.index(camera_id)]
        except ValueError:
            raise KeyError(f"no camera {camera_id!r} in this set; cameras are {self.camera_ids}") from None

    @property
    def present(self):
        """Number of cameras with a frame in this set."""
        return sum(f is not None for f in self.frames)

    @property
    def fell_out(self):
        """The ids of the cameras that should have had a frame in this set and have none."""
        return tuple(cid for cid, miss in zip(self.camera_ids, self.missing) if miss)


@dataclass(frozen=True)
class CaptureStats:
    """Totals so far: sets read, mean and max skew over sets with two or more frames, per-camera status."""

    sets: int
    skew_mean_s: float
    skew_max_s: float
    cameras: tuple


class _Worker:
    """A capture thread serving one channel's jobs, one at a time."""

    _STOP = object()

    def __init__(self, channel):
        self.channel = channel
        self._jobs = queue.SimpleQueue()
        self.thread = threading.Thread(target=self._run, name=f"capture-{channel.camera_id}", daemon=True)
        self.thread.start()

    def submit(self, job):
        self._jobs.put(job)

    def stop(self):
        self._jobs.put(self._STOP)

    def _run(self):
        while True:
            job = self._jobs.get()
            if job is self._STOP:
                break
            job.finish(self.channel.serve(job))
        self.channel.close_source()


class MultiCapture(Stream):
    """Read ``sources`` (FrameSource objects with distinct camera ids) in lockstep.

    offsets_s : per-camera start time in its own file, a dict by camera id or a sequence (files only).
    fps : the rate of the set timeline for files; the first camera's rate unless given.
    threaded : a capture thread per camera; True by default when any source is a live device.
    timeout_s : how long a read waits for a camera (threaded mode only) before marking it stalled.
    retry_interval_s, max_retries : reopening failed cameras; defaults 1 s and forever for live cameras,
        0 s (next set) and 3 for files.
    index_maps : per camera, a function set index -> frame index or None (replaces offsets; session replay).
    allow_missing : start even if some cameras cannot be opened (they start disconnected).
    max_sets : stop after this many sets (None: until every camera has ended).
    """

    def __init__(self, sources, *, offsets_s=None, fps=None, threaded=None, timeout_s=2.0,
                 retry_interval_s=None, max_retries="default", index_maps=None, stop_at_first_end=False,
                 allow_missing=False, open_timeout_s=15.0, max_sets=None, max_reconnects="default"):
        sources = list(sources)
        if not sources or not all(isinstance(s, FrameSource) for s in sources):
            raise ValueError("sources must be a non-empty list of FrameSource objects")
        ids = [s.camera_id for s in sources]
        if len(set(ids)) != len(ids):
            raise ValueError(f"camera ids must be distinct, got {ids}")
        if not timeout_s > 0:
            raise ValueError(f"timeout_s must be positive, got {timeout_s!r}")
        if fps is not None and not fps > 0:
            raise ValueError(f"fps must be positive, got {fps!r}")
        self.camera_ids = tuple(ids)
        self._offsets = self._per_camera("offsets_s", offsets_s, 0.0)
        self._maps = self._per_camera("index_maps", index_maps, None)
        self._fps = fps
        self._threaded = threaded
        self.timeout_s = float(timeout_s)
        self._retry_interval = retry_interval_s
        self._max_retries = max_retries
        if max_reconnects not in ("default", None) and (isinstance(max_reconnects, bool) or
                                                         not isinstance(max_reconnects, int) or max_reconnects < 0):
            raise ValueError(f"max_reconnects must be a whole number >= 0 or None, got {max_reconnects!r}")
        self._max_reconnects = max_reconnects
        self.stop_at_first_end = bool(stop_at_first_end)
        self.allow_missing = bool(allow_missing)
        self.open_timeout_s = float(open_timeout_s)
        if max_sets is not None and int(max_sets) < 0:
            raise ValueError(f"max_sets must be >= 0 or None, got {max_sets!r}")
        self.max_sets = None if max_sets is None else int(max_sets)
        self._channels = [Channel(s) for s in sources]
        self._workers = {}
        self._opened = False
        self._set_index = 0
        self._skew_sum = 0.0
        self._skew_n = 0
        self._skew_max = float("nan")

    def _per_camera(self, name, value, default):
        if value is None:
            return {cid: default for cid in self.camera_ids}
        if isinstance(value, dict):
            unknown = set(value) - set(self.camera_ids)
            if unknown:
                raise ValueError(f"{name} names unknown cameras {sorted(unknown)}; cameras are {self.camera_ids}")
            return {cid: value.get(cid, default) for cid in self.camera_ids}
        value = list(value)
        if len(value) != len(self.camera_ids):
            raise ValueError(f"{name} needs one entry per camera ({len(self.camera_ids)}), got {len(value)}")
        return dict(zip(self.camera_ids, value))

    # -- opening and closing -----------------------------------------------------------------------------------
    @property
    def threaded(self):
        return bool(self._threaded)

    def open(self):
        """Open every source (in parallel when threaded); raises CaptureError naming the cameras that failed,
        unless ``allow_missing`` (then they start disconnected and are retried)."""
        if self._opened:
            return self
        if self._threaded is None:
            self._threaded = any(ch.live for ch in self._channels)
        jobs = [Job(-1, reopen=True, open_only=True) for _ in self._channels]
        for ch, job in zip(self._channels, jobs):
            ch.inflight = job
        if self._threaded:
            for ch, job in zip(self._channels, jobs):
                worker = self._workers[ch.camera_id] = _Worker(ch)
                worker.submit(job)
            deadline = time.monotonic() + self.open_timeout_s
            results = [job.wait(deadline) for job in jobs]
        else:
            results = [ch.serve(job) for ch, job in zip(self._channels, jobs)]
        failures = []
        now = time.monotonic()
        for ch, result in zip(self._channels, results):
            if result is OPENED:
                ch.inflight = None
                continue
            reason = result.reason if isinstance(result, Fault) else f"did not open within {self.open_timeout_s:g} s"
            if result is not TIMEOUT:
                ch.inflight = None
            failures.append((ch, reason))
            ch.disconnect_at_open(reason, now)
        if failures and not self.allow_missing:
            self.close()
            names = ", ".join(ch.source.name for ch, _ in failures)
            detail = "; ".join(f"{ch.camera_id}: {reason}" for ch, reason in failures)
            raise CaptureError(names, f"cannot open ({detail})" if len(self._channels) > 1 else reason)
        self._configure()
        self._opened = True
        return self

    def _configure(self):
        """Fill in per-camera timing once the sources are open."""
        any_live = any(ch.live for ch in self._channels)
        if not self._threaded and any_live:
            logger.info("live cameras read without capture threads: no stall detection")
        ref = self._fps
        if ref is None:
            for ch in self._channels:
                if ch.properties is not None and math.isfinite(ch.properties.fps):
                    ref = ch.properties.fps
                    break
        self.fps = ref if ref is not None else 30.0
        self.live = any_live
        self.retry_interval_s = (self._retry_interval if self._retry_interval is not None
                                 else (1.0 if any_live else 0.0))
        self.max_retries = (self._max_retries if self._max_retries != "default"
                            else (None if any_live else 3))
        self.max_reconnects = (self._max_reconnects if self._max_reconnects != "default"
                               else (None if any_live else 10))
        for ch in self._channels:
            ch.configure(offset_s=float(self._offsets[ch.camera_id]), set_fps=self.fps,
                         index_map=self._maps[ch.camera_id], timeout_s=self.timeout_s,
                         retry_interval_s=self.retry_interval_s, max_retries=self.max_retries,
                         max_reconnects=self.max_reconnects)

    def close(self):
        """Stop the capture threads and close every source. A thread still blocked in a read is abandoned
        (it closes its source when the read returns)."""
        for worker in self._workers.values():
            worker.stop()
        for cid, worker in self._workers.items():
            worker.thread.join(timeout=self.timeout_s)
            if worker.thread.is_alive():
                logger.warning("%s: capture thread still blocked in a read; abandoning it", cid)
        if not self._workers:
            for ch in self._channels:
                ch.close_source()
        self._workers = {}
        self._opened = False

    @property
    def is_open(self):
        return self._opened

    # -- reading -------------------------------------------------------------------------------------------------
    def read(self):
        """The next FrameSet, or None when every camera has ended or been lost."""
        if not self._opened:
            raise CaptureError(", ".join(self.camera_ids), "read() on a MultiCapture that is not open")
        if self._finished() or (self.max_sets is not None and self._set_index >= self.max_sets):
            return None
        n = self._set_index
        jobs = self._submit(n)
        if not jobs and not any(ch.state == "ok" for ch in self._channels):
            # every camera is failing: wait for the next retry instead of spinning through empty sets
            wake = min((ch.retry_at for ch in self._channels if ch.state == "disconnected"), default=None)
            if wake is not None:
                time.sleep(min(max(0.0, wake - time.monotonic()), self.timeout_s))
            jobs = self._submit(n)
        results = {}
        if self._threaded:
            deadline = time.monotonic() + self.timeout_s
            for cid, job in jobs.items():
                results[cid] = job.wait(deadline)
        else:
            for ch in self._channels:
                if ch.camera_id in jobs:
                    results[ch.camera_id] = ch.serve(jobs[ch.camera_id])
        frames, missing = [], []
        before = [ch.missing for ch in self._channels]
        now = time.monotonic()
        for ch, was in zip(self._channels, before):
            result = results.get(ch.camera_id)
            frame = None
            if ch.camera_id in jobs:
                frame = ch.accept(jobs[ch.camera_id], result, now)
            elif ch.expects_frame(n):
                ch.missing += 1
            frames.append(frame)
            missing.append(ch.missing > was)
        if ((self.stop_at_first_end and any(ch.state == "ended" for ch in self._channels))
                or (all(f is None for f in frames) and self._finished())):
            for ch, was in zip(self._channels, before):  # no set is given out: none was missed
                ch.missing = was
            return None
        self._set_index = n + 1
        skew = self._skew(frames)
        return FrameSet(n, self.camera_ids, tuple(frames), skew, self.status(), tuple(missing))

    def _submit(self, n):
        """Create (and, when threaded, hand out) the jobs for set ``n``; returns them by camera id."""
        now = time.monotonic()
        jobs = {}
        for ch in self._channels:
            job = ch.job_for(n, now)
            if job is not None:
                jobs[ch.camera_id] = job
                if self._threaded:
                    self._workers[ch.camera_id].submit(job)
        return jobs

    def _finished(self):
        return all(ch.state in ("ended", "lost") for ch in self._channels)

    def _skew(self, frames):
        stamps = [f.timestamp_s - ch.offset_s for f, ch in zip(frames, self._channels) if isinstance(f, Frame)]
        if len(stamps) < 2:
            return float("nan")
        skew = max(stamps) - min(stamps)
        self._skew_sum += skew
        self._skew_n += 1
        self._skew_max = skew if not self._skew_max >= skew else self._skew_max
        return skew

    def status(self):
        """A CameraStatus per camera, in camera order."""
        return tuple(CameraStatus(ch.camera_id, ch.state, ch.reason, ch.frames, ch.missing, ch.dropped,
                                  ch.reconnects, ch.damaged) for ch in self._channels)

    def properties(self):
        """Per camera id, the SourceProperties it had when last open (None if it never opened)."""
        return {ch.camera_id: ch.properties for ch in self._channels}

    def stats(self):
        mean = self._skew_sum / self._skew_n if self._skew_n else float("nan")
        return CaptureStats(self._set_index, mean, self._skew_max, self.status())
