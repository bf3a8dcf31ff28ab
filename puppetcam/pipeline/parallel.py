"""Work spread over threads within one take, without changing a bit of the result.

Replay's steps depend on each other (the search of frame t goes around the solve of frame t-1), so what runs
alongside is what does not feed back: the decoding of the next frame-sets (:class:`Prefetch`, one thread reading
ahead into a bounded queue, in order) and the detection of one frame-set's cameras on a thread pool (the
tracker's ``executor``). OpenCV and the numba kernels release the GIL, so those threads overlap on several
cores; the Python glue around them does not.

Every thread is stopped and joined when its context exits, by an exception, a consumer that stops early or a
KeyboardInterrupt alike.
"""

from __future__ import annotations

import operator
import os
import queue
import threading
from concurrent.futures import ThreadPoolExecutor

DEPTH = 2  # frame-sets decoded ahead: enough to hide the decoding's jitter, few images held
_END = object()


def cpu_count():
    """The cores this process may run on (its affinity, where the platform tells), at least 1."""
    if hasattr(os, "process_cpu_count"):  # Python 3.13
        n = os.process_cpu_count()
    elif hasattr(os, "sched_getaffinity"):
        n = len(os.sched_getaffinity(0))
    else:
        n = os.cpu_count()
    return max(1, n or 1)


def default_workers(n_cameras):
    """The default ``workers`` of a replay of ``n_cameras`` cameras: the cores this process may use, at most
    one per camera (more workers than cameras have nothing to detect). One camera: 2 where there are two cores
    (its decoding runs ahead on a thread of its own)."""
    return max(1, min(cpu_count(), max(2, int(n_cameras))))


def check_workers(workers, *, name="workers"):
    """``workers`` (an int, or a numpy integer) as an int >= 1; ValueError naming ``name`` otherwise."""
    try:
        n = None if isinstance(workers, bool) else operator.index(workers)
    except TypeError:
        n = None
    if n is None or n < 1:
        raise ValueError(f"{name} must be a whole number >= 1 (1: one thread, the sequential replay), got "
                         f"{workers!r}")
    return n


class Prefetch:
    """Iterate ``stream`` (anything iterable, e.g. a MultiCapture) on a thread, ``depth`` items ahead, in order.

    Use as a context manager; iterating gives the stream's items, then re-raises in the consumer whatever the
    stream raised (after the items before it). Leaving the context (normally, by an exception, or after a
    ``break``) stops the thread and joins it; the stream is not read again after that.
    """

    def __init__(self, stream, *, depth=DEPTH, name="replay-decode"):
        self._stream = stream
        self._queue = queue.Queue(maxsize=max(1, int(depth)))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close()
        return False

    def _run(self):
        try:
            for item in self._stream:
                if not self._put((item, None)):
                    return
            self._put((_END, None))
        except BaseException as exc:  # handed to the consumer, raised there
            self._put((_END, exc))

    def _put(self, entry):
        """Queue ``entry`` unless stopped; False once the consumer has gone."""
        while not self._stop.is_set():
            try:
                self._queue.put(entry, timeout=0.05)  # wakes to see a stop while the queue is full
                return True
            except queue.Full:
                continue
        return False

    def __iter__(self):
        while True:
            item, exc = self._queue.get()
            if exc is not None:
                raise exc
            if item is _END:
                return
            yield item

    def close(self):
        """Stop reading ahead and join the thread (the item it is reading is finished first, then dropped)."""
        self._stop.set()
        while self._thread.is_alive():
            self._drain()
            self._thread.join(timeout=0.05)
        self._drain()

    def _drain(self):
        try:
            while True:
                self._queue.get_nowait()
        except queue.Empty:
            pass


def detection_pool(workers, n_cameras):
    """A thread pool for detecting a frame-set's cameras alongside the calling thread (which does one of them):
    ``workers`` cameras at once at most, so ``min(workers, n_cameras) - 1`` threads; None when that is none."""
    threads = min(int(workers), int(n_cameras)) - 1
    if threads < 1:
        return None
    return ThreadPoolExecutor(max_workers=threads, thread_name_prefix="replay-detect")
