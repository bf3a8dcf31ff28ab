"""Where a batch's takes run: one after the other in this process, or in local worker processes.

An executor is a context manager with ``run(specs, on_frames, on_result, *, gather=False)``: it runs
``task(spec, progress=..., gather=...)`` (:func:`~puppetcam.batch.take.run_take`) for every spec, calls
``on_frames(name, frames_so_far)`` as a take advances (``frames_so_far`` counts from 0 again when a take is
retried) and ``on_result(result)`` as each take ends, from any thread. One executor can run several batches (the
benchmark keeps its workers warm that way). The Dask executor is in :mod:`.dask_executor`.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import queue
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool

from ..pipeline.parallel import cpu_count
from .spec import TakeResult
from .take import run_take

REPORT_EVERY_S = 0.2  # how often a worker sends a take's frame count (a message per frame would cost more)


class FrameCounter:
    """The ``progress`` a task gets: counts frame-sets and sends ``send(name, count)`` at most every
    REPORT_EVERY_S seconds, and once more from :meth:`flush`."""

    def __init__(self, name, send):
        self.name, self.send, self.count, self._last = name, send, 0, 0.0

    def update(self, n=1):
        self.count += n
        now = time.monotonic()
        if now - self._last >= REPORT_EVERY_S:
            self._last = now
            self.send(self.name, self.count)

    def flush(self):
        self.send(self.name, self.count)


class SequentialExecutor:
    """Every take in this process, in order (``--jobs 1``)."""

    def __init__(self, *, task=run_take):
        self.task = task
        self.jobs = 1

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def run(self, specs, on_frames, on_result, *, gather=False):
        for spec in specs:
            counter = FrameCounter(spec.name, on_frames)
            on_frames(spec.name, 0)
            result = self.task(spec, progress=counter, gather=gather)
            counter.flush()
            on_result(result)


# --- local processes ------------------------------------------------------------------------------------------

_QUEUE = None  # in a worker process: where its takes' frame counts go


def _init_worker(q):
    global _QUEUE
    _QUEUE = q
    # the takes' warnings reach the summary through their results; a line per damaged frame from every worker
    # would bury the progress bar
    logging.getLogger("puppetcam").setLevel(logging.ERROR)
    import cv2

    cv2.setNumThreads(1)  # one take per core: OpenCV's own threads would only compete with the other workers


def _send(name, count):
    _QUEUE.put(("frames", name, count))


def _process_task(task, spec, gather):
    _QUEUE.put(("start", spec.name, os.getpid()))
    counter = FrameCounter(spec.name, _send)
    result = task(spec, progress=counter, gather=gather)
    counter.flush()
    return result


class ProcessExecutor:
    """Takes in ``jobs`` local worker processes (``spawn`` by default: a clean interpreter each, no forked locks
    or threads; the solver's compiled loops load from numba's cache). A worker process that dies (a crash in a
    library, the out-of-memory killer) breaks the pool: the takes it was running are retried on a new pool up to
    ``retries`` times, the others go on."""

    def __init__(self, jobs=None, *, task=run_take, start_method="spawn", retries=2):
        self.jobs = int(jobs or cpu_count())
        if self.jobs < 1:
            raise ValueError(f"jobs must be at least 1, got {jobs}")
        self.task, self.retries = task, int(retries)
        self._ctx = multiprocessing.get_context(start_method)
        self._pool = None
        self._queue = None

    def __enter__(self):
        self._queue = self._ctx.Queue()
        self._pool = self._new_pool()
        return self

    def __exit__(self, *exc):
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        return False

    def _new_pool(self):
        return ProcessPoolExecutor(max_workers=self.jobs, mp_context=self._ctx, initializer=_init_worker,
                                   initargs=(self._queue,))

    def run(self, specs, on_frames, on_result, *, gather=False):
        started, lock, stop = set(), threading.Lock(), threading.Event()

        def handle(msg):
            if msg[0] == "start":
                with lock:
                    started.add(msg[1])
                on_frames(msg[1], 0)
            else:
                on_frames(msg[1], msg[2])

        def drain():
            while not stop.is_set():
                try:
                    handle(self._queue.get(timeout=0.1))
                except queue.Empty:
                    continue

        def drain_now():
            while True:
                try:
                    handle(self._queue.get_nowait())
                except queue.Empty:
                    return

        reader = threading.Thread(target=drain, name="puppetcam-batch-progress", daemon=True)
        reader.start()
        try:
            self._run(specs, on_result, gather, started, lock, drain_now)
        finally:
            stop.set()
            reader.join()
            drain_now()  # what the workers sent last

    def _run(self, specs, on_result, gather, started, lock, drain_now):
        pending = {s.name: s for s in specs}
        attempts = dict.fromkeys(pending, 0)
        while pending:
            futures = {self._pool.submit(_process_task, self.task, s, gather): s for s in pending.values()}
            broken = []
            for fut in as_completed(futures):
                spec = futures[fut]
                try:
                    result = fut.result()
                except BrokenProcessPool:
                    broken.append(spec)
                    continue
                except Exception as exc:  # noqa: BLE001 - e.g. a task that does not pickle: that take fails
                    result = TakeResult(spec.name, "failed", out_dir=spec.out_dir,
                                        error=f"could not run in a worker process: {type(exc).__name__}: {exc}")
                del pending[spec.name]
                on_result(result)
            if not broken:
                break
            # a worker died: every take still in the pool is lost with it; only those that had started count
            self._pool.shutdown(wait=True, cancel_futures=True)
            drain_now()  # the start messages of the takes the dead pool had begun
            self._pool = self._new_pool()
            with lock:
                ran = {s.name for s in broken} & started
                started.clear()
            for spec in broken:
                if spec.name in ran:
                    attempts[spec.name] += 1
                if attempts[spec.name] > self.retries:
                    del pending[spec.name]
                    on_result(TakeResult(spec.name, "failed", out_dir=spec.out_dir,
                                         error=f"its worker process died while replaying it, {attempts[spec.name]} "
                                               "times (a crash in a library or the out-of-memory killer); the "
                                               "other takes went on"))

