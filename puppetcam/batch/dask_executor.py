"""Takes on Dask: a scheduler's workers (``tcp://HOST:8786``) or a ``LocalCluster`` on this machine ("local").

Each take is one task (:func:`~puppetcam.batch.take.run_take` on the worker). A worker that dies mid-take is
noticed by the scheduler, which runs the take again on another worker (up to its
``distributed.scheduler.allowed-failures``, 3 by default; then the take fails with ``KilledWorker``); ``retries``
also resubmits a task whose run raised. A take's own failure (a corrupt session) is its result, never retried.
Frame counts come back as Dask events (``Worker.log_event`` / ``Client.subscribe_topic``).

Needs the extra ``pip install puppetcam[dask]``; nothing else in puppetcam imports Dask.
"""

from __future__ import annotations

import logging
import os
import uuid

from ..pipeline.parallel import cpu_count
from .executors import FrameCounter
from .spec import TakeResult
from .take import run_take

DEFAULT_TIMEOUT_S = 5.0

# Our own LocalCluster's configuration; a remote cluster's workers keep theirs (docs/batch.md).
# - MALLOC_TRIM_THRESHOLD_, which Dask's nannies set in their workers to hand freed memory back to the system:
#   setting it turns off glibc's adaptive mmap threshold, so every frame's image buffers (about 1 MB each) are
#   mapped and zeroed afresh: 11x the page faults and 1.3x the CPU per take, measured (docs/batch.md).
# - the diagnostics, slowed or off: the statistical profiler (each worker's stacks sampled every 10 ms), the event
#   loops' 20 ms tick monitor and the 0.5 s system monitor kept 0.13-0.15 of this 2-core machine's cores busy
#   while the cluster sat idle, 0.04 with these settings. They feed the dashboard's profile and load plots, which
#   a batch of takes can do without.
LOCAL_CLUSTER_CONFIG = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,  # None: not set
                        "distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                        "distributed.admin.system-monitor.interval": "2s"}


def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise ValueError("--dask needs Dask, which is not installed: pip install 'puppetcam[dask]'") from None
    return distributed


def _dask_task(spec, *, task, gather, topic):
    import cv2
    from distributed import get_worker

    cv2.setNumThreads(1)  # one take per worker thread: OpenCV's own threads would compete with the other workers
    worker = get_worker()
    counter = FrameCounter(spec.name, lambda name, count: worker.log_event(topic, (name, count)))
    counter.flush()  # "started"
    result = task(spec, progress=counter, gather=gather)
    counter.flush()
    return result


def _restore_environ(before):
    """This process's environment as ``before``: a Dask nanny writes its workers' variables (OMP_NUM_THREADS=1,
    PYTHONHASHSEED, ...) into the process it runs in before each spawn, and every process started from here later
    (the local processes executor's workers, a subprocess) would inherit them."""
    for name in set(os.environ) - set(before):
        del os.environ[name]
    for name, value in before.items():
        if os.environ.get(name) != value:
            os.environ[name] = value


class SchedulerUnreachable(OSError):
    """No Dask scheduler answered at the address given."""


class DaskExecutor:
    """address : "local" (a LocalCluster of ``jobs`` worker processes, one thread each) or a scheduler's address
    (``tcp://HOST:8786``); timeout_s : how long to wait for the scheduler before giving up; retries : Dask's
    resubmissions of a task that raised; client : a connected ``distributed.Client`` to use instead (it stays
    open: its owner closes it); quiet : Dask's loggers at WARNING (they log every start and stop at INFO)."""

    def __init__(self, address="local", *, jobs=None, timeout_s=DEFAULT_TIMEOUT_S, retries=2, task=run_take,
                 client=None, quiet=True):
        if not isinstance(address, str) or not address.strip():
            raise ValueError(f"--dask expects 'local' or a scheduler address such as tcp://HOST:8786, got {address!r}")
        if not timeout_s > 0:
            raise ValueError(f"--dask-timeout must be positive seconds, got {timeout_s!r}")
        self.address, self.timeout_s, self.retries, self.task = address.strip(), float(timeout_s), int(retries), task
        self.jobs, self.quiet = jobs, quiet
        self.client = client
        self._own_client = client is None
        self._cluster = None
        self._environ = None  # this process's environment before our LocalCluster's nannies wrote into it

    @property
    def local(self):
        return self.address == "local"

    def __enter__(self):
        distributed = _import_distributed()
        if self.quiet:
            logging.getLogger("distributed").setLevel(logging.WARNING)
        if self.client is None:
            self.client = self._local_client(distributed) if self.local else self._remote_client(distributed)
        self.jobs = len(self.client.scheduler_info().get("workers", {})) or self.jobs
        return self

    def _local_client(self, distributed):
        import dask

        # the workers take the configuration they start with (a nanny restarts a dead one with the same)
        self._environ = dict(os.environ)
        with dask.config.set(LOCAL_CLUSTER_CONFIG):
            try:
                self._cluster = distributed.LocalCluster(
                    n_workers=int(self.jobs or cpu_count()), threads_per_worker=1, processes=True,
                    dashboard_address=":0", silence_logs=logging.ERROR)
            finally:
                _restore_environ(self._environ)
            return distributed.Client(self._cluster, timeout=max(self.timeout_s, 30.0))

    def _remote_client(self, distributed):
        try:
            return distributed.Client(self.address, timeout=self.timeout_s)
        except (OSError, TimeoutError) as exc:
            raise SchedulerUnreachable(
                f"no Dask scheduler answered at {self.address} within {self.timeout_s:g} s ({exc}). Start one "
                f"there ('dask scheduler', then 'dask worker {self.address}' on each machine), check the host "
                "and port (8786 by default) and the firewall, or use --dask local for a cluster on this "
                "machine") from None
        except ValueError as exc:  # an address Dask cannot parse
            raise ValueError(f"--dask {self.address}: {exc}; give tcp://HOST:PORT or 'local'") from None

    def __exit__(self, *exc):
        if self.client is not None and self._own_client:
            self.client.close()
            self.client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None
            _restore_environ(self._environ)  # a nanny that restarted a dead worker wrote its variables again
        return False

    def run(self, specs, on_frames, on_result, *, gather=False):
        distributed = _import_distributed()
        run_id = uuid.uuid4().hex[:8]
        topic = f"puppetcam-batch-{run_id}"
        self.client.subscribe_topic(topic, lambda event: on_frames(*event[1]))
        try:
            futures = self.client.map(_dask_task, list(specs), task=self.task, gather=gather, topic=topic,
                                      retries=self.retries, pure=False,
                                      key=[f"puppetcam-take-{run_id}-{i}" for i in range(len(specs))])
            spec_of = {f.key: s for f, s in zip(futures, specs)}
            for fut in distributed.as_completed(futures):
                spec = spec_of[fut.key]
                try:
                    result = fut.result()
                except distributed.KilledWorker:
                    result = TakeResult(spec.name, "failed", out_dir=spec.out_dir,
                                        error="every Dask worker that replayed it died (distributed.scheduler."
                                              "allowed-failures reached): a crash or the workers' memory limit")
                except Exception as exc:  # noqa: BLE001 - e.g. a worker without puppetcam: that take fails
                    result = TakeResult(spec.name, "failed", out_dir=spec.out_dir,
                                        error=f"on Dask: {type(exc).__name__}: {exc}")
                fut.release()
                on_result(result)
        finally:
            self.client.unsubscribe_topic(topic)
