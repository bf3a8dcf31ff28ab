"""Detection, solving and overlay drawing for the worker: in the worker's thread, or in a process of its own.

The solver's numba kernels hold Python's GIL while they run (tens of ms for a cold solve), which would stall
the GUI thread's Python code for as long; :class:`SolverProcess` runs the tracker in a separate process so the
GUI thread never waits for it. Both classes have the same interface: ``step(images, index, time_s) -> (FrameFit,
overlays)`` (overlays: BGR images or None per camera), ``limb_codes`` (the last fit's per-limb depth
configuration, :meth:`puppetcam.solve.flips.LimbFlipper.codes`, read here so the GUI thread need not),
``reset()``, ``adopt(result)``, ``set_profiles(profiles)`` and ``close()`` (True when the solver is gone).
"""

from __future__ import annotations

import logging
import multiprocessing
import time

from puppetcam.markers import MarkerDetector
from puppetcam.pipeline import Tracker
from puppetcam.solve.flips import LimbFlipper, has_depth_choices, limbs

from ..widgets.overlay import overlay_image

log = logging.getLogger(__name__)


class LocalSolver:
    """The tracker in the calling thread."""

    def __init__(self, puppet, cameras, profiles, camera_ids, tracker_options):
        """profiles : one ColourProfile per camera (or one for all)."""
        self.puppet = puppet
        self.cameras = list(cameras)
        self.camera_ids = tuple(camera_ids)
        self.profiles = list(profiles) if isinstance(profiles, (list, tuple)) else [profiles] * len(self.cameras)
        detectors = [MarkerDetector(p, puppet.marker_names) for p in self.profiles]
        self.tracker = Tracker(puppet, self.cameras, detectors, **dict(tracker_options or {}))
        self.limb_codes = ()

    def step(self, images, index, time_s):
        fit = self.tracker.step(images, index=index, time_s=time_s)
        self.limb_codes = fit_limb_codes(self.puppet, fit, self.cameras)
        overlays = [None if img is None else overlay_image(img, self.puppet, self.cameras[c], fit, c,
                                                            self.camera_ids[c])
                    for c, img in enumerate(images)]
        return fit, overlays

    def reset(self):
        self.tracker.reset()

    def adopt(self, result):
        """Track on from ``result`` (a pose the animator chose) instead of the last fit."""
        self.tracker.adopt(result)

    def set_profiles(self, profiles):
        """Detect camera c with ``profiles[c]`` from the next frame on (a camera whose profile did not change keeps
        its detector and the hues it adapted)."""
        for c, profile in enumerate(profiles):
            if profile is not self.profiles[c]:
                self.tracker.set_detector(c, MarkerDetector(profile, self.puppet.marker_names))
                self.profiles[c] = profile

    def close(self):
        return True


def fit_limb_codes(puppet, fit, cameras):
    """The per-limb configuration of a FrameFit's pose (its first hypothesis), () when it has no usable pose."""
    r = fit.result
    if fit.failed or r is None or r.pose is None or any(v is None for v in r.views):
        return ()
    if not has_depth_choices(fit.points_px):  # per frame: skip the flipper's problem where nothing can flip
        return (0,) * len(limbs(puppet))
    return LimbFlipper(puppet, fit.points_px, cameras).codes(r)


def _serve(conn, args):
    """The solver process: ("ready", ...) once the tracker is made, then step / reset requests in, (status, fit,
    overlays) out, until None or EOF; adopt / profiles requests are answered by nothing."""
    try:
        solver = LocalSolver(*args)
    except Exception as exc:  # reported to the worker, which shows it
        conn.send(("error", f"{type(exc).__name__}: {exc}", None))
        return
    conn.send(("ready", None, None))
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        if msg is None:
            return
        kind, payload = msg
        if kind == "reset":
            solver.reset()
            continue
        if kind == "adopt":
            try:
                solver.adopt(payload)
            except ValueError as exc:  # a pose for other cameras: the tracking goes on from its own
                log.warning("the solver could not adopt the chosen pose: %s", exc)
            continue
        if kind == "profiles":
            solver.set_profiles(payload)
            continue
        try:
            fit, overlays = solver.step(*payload)
            conn.send(("ok", fit, (overlays, solver.limb_codes)))
        except Exception as exc:  # reported to the worker, which shows it
            conn.send(("error", f"{type(exc).__name__}: {exc}", None))


# The first frame-set compiles the detector's and the solver's kernels when numba's cache is empty (the first run
# after an install): 90-100 s measured on this 2-core machine with the test suite running beside it, a few
# seconds once cached. A hung process is still caught: every later frame-set has answer_timeout_s.
FIRST_ANSWER_TIMEOUT_S = 300.0


class Cancelled(Exception):
    """The worker was asked to stop while it waited for the solver process."""


class SolverProcess:
    """The tracker in a process of its own (spawned: safe beside Qt's threads).

    cancel : a threading.Event; while waiting for the process (to start, or to answer), its being set raises
    :class:`Cancelled`. The first frame is sent only once the process says it is ready: until then it reads
    nothing, and a frame-set of images (megabytes, more than a pipe holds) would block the worker in ``send``
    for the whole start-up (seconds on a busy machine), deaf to a stop.
    """

    def __init__(self, puppet, cameras, profiles, camera_ids, tracker_options, *, cancel=None,
                 start_timeout_s=60.0, answer_timeout_s=30.0, first_answer_timeout_s=FIRST_ANSWER_TIMEOUT_S):
        ctx = multiprocessing.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(child, (puppet, list(cameras), profiles, tuple(camera_ids),
                                                              dict(tracker_options or {}))),
                                 name="puppetcam-solver", daemon=True)
        self._proc.start()
        child.close()
        self.start_timeout_s = float(start_timeout_s)
        self.answer_timeout_s = float(answer_timeout_s)
        self.first_answer_timeout_s = float(first_answer_timeout_s)
        self._answered = False
        self._ready = False
        self._cancel = cancel
        self._gone = None  # close()'s verdict
        self.limb_codes = ()

    @property
    def pid(self):
        return self._proc.pid

    def _receive(self, timeout_s, waiting_for):
        """The process's next message; Cancelled when asked to stop meanwhile, RuntimeError when it ends or does not
        send within ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while not self._conn.poll(0.05):
            if self._cancel is not None and self._cancel.is_set():
                raise Cancelled()
            if not self._proc.is_alive():
                raise RuntimeError(f"the solver process ended (exit code {self._proc.exitcode}) before it "
                                   f"could {waiting_for}")
            if time.monotonic() >= deadline:
                raise RuntimeError(f"the solver process did not {waiting_for} within {timeout_s:.0f} s")
        try:
            return self._conn.recv()
        except EOFError:
            raise RuntimeError(f"the solver process ended (exit code {self._proc.exitcode})") from None

    def _wait_until_ready(self):
        if self._ready:
            return
        status, detail, _ = self._receive(self.start_timeout_s, "start")
        if status != "ready":
            raise RuntimeError(f"the solver process could not start: {detail}")
        self._ready = True

    def step(self, images, index, time_s):
        self._wait_until_ready()
        self._conn.send(("step", (list(images), int(index), float(time_s))))
        timeout = self.answer_timeout_s if self._answered else max(self.first_answer_timeout_s,
                                                                     self.answer_timeout_s)
        status, fit, rest = self._receive(timeout, "answer")
        self._answered = True
        if status != "ok":
            raise RuntimeError(f"in the solver process: {fit}")
        overlays, self.limb_codes = rest
        return fit, overlays

    def reset(self):
        self._conn.send(("reset", None))

    def set_profiles(self, profiles):
        self._conn.send(("profiles", list(profiles)))

    def adopt(self, result):
        self._conn.send(("adopt", result))

    def close(self, timeout_s=5.0, *, grace_s=1.0):
        """End the process and wait for it: asked to end when it is running (``grace_s`` to do so), terminated when
        it is still starting (it would not read the request until it runs) or does not end, killed as a last resort.
        Returns True when the process is gone, False (and a warning naming it) when it would not end within
        ``timeout_s``. Calling it again returns the same."""
        if self._gone is not None:
            return self._gone
        deadline = time.monotonic() + timeout_s

        def left():
            return max(0.0, deadline - time.monotonic())
        if self._ready:
            try:
                self._conn.send(None)
            except (BrokenPipeError, OSError):
                pass
            self._proc.join(min(grace_s, left()))
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(left() / 2)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join(left())
        self._conn.close()
        self._gone = not self._proc.is_alive()
        if not self._gone:
            log.warning("the solver process (pid %s) did not end within %.0f s of being asked, terminated and "
                        "killed", self._proc.pid, timeout_s)
        return self._gone
