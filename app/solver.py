"""Detection, solving and overlay drawing for the worker: in the worker's thread, or in a process of its own.

The solver's numba kernels hold Python's GIL while they run (tens of ms for a cold solve), which would stall
the GUI thread's Python code for as long; :class:`SolverProcess` runs the tracker in a separate process so the
GUI thread never waits for it. Both classes have the same interface: ``step(images, index, time_s) -> (FrameFit,
overlays)`` (overlays: BGR images or None per camera), ``reset()``, ``set_profiles(profiles)`` and ``close()``.
"""

from __future__ import annotations

import multiprocessing

from puppetcam.markers import MarkerDetector
from puppetcam.pipeline import Tracker

from .overlay import overlay_image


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

    def step(self, images, index, time_s):
        fit = self.tracker.step(images, index=index, time_s=time_s)
        overlays = [None if img is None else overlay_image(img, self.puppet, self.cameras[c], fit, c,
                                                            self.camera_ids[c])
                    for c, img in enumerate(images)]
        return fit, overlays

    def reset(self):
        self.tracker.reset()

    def set_profiles(self, profiles):
        """Detect camera c with ``profiles[c]`` from the next frame on (a camera whose profile did not change keeps
        its detector and the hues it adapted)."""
        for c, profile in enumerate(profiles):
            if profile is not self.profiles[c]:
                self.tracker.set_detector(c, MarkerDetector(profile, self.puppet.marker_names))
                self.profiles[c] = profile

    def close(self):
        pass


def _serve(conn, args):
    """The solver process: step / reset requests in, (status, fit, overlays) out, until None or EOF."""
    solver = LocalSolver(*args)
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
        if kind == "profiles":
            solver.set_profiles(payload)
            continue
        try:
            conn.send(("ok",) + solver.step(*payload))
        except Exception as exc:  # reported to the worker, which shows it
            conn.send(("error", f"{type(exc).__name__}: {exc}", None))


class Cancelled(Exception):
    """The worker was asked to stop while it waited for the solver process."""


class SolverProcess:
    """The tracker in a process of its own (spawned: safe beside Qt's threads).

    cancel : a threading.Event; while waiting for an answer, its being set raises :class:`Cancelled`.
    """

    def __init__(self, puppet, cameras, profiles, camera_ids, tracker_options, *, cancel=None,
                 start_timeout_s=60.0):
        ctx = multiprocessing.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(child, (puppet, list(cameras), profiles, tuple(camera_ids),
                                                              dict(tracker_options or {}))),
                                 name="puppetcam-solver", daemon=True)
        self._proc.start()
        child.close()
        self.start_timeout_s = float(start_timeout_s)
        self._first = True
        self._cancel = cancel

    def step(self, images, index, time_s):
        self._conn.send(("step", (list(images), int(index), float(time_s))))
        timeout = self.start_timeout_s if self._first else 30.0
        waited = 0.0
        while not self._conn.poll(0.05):
            waited += 0.05
            if self._cancel is not None and self._cancel.is_set():
                raise Cancelled()
            if waited >= timeout or not self._proc.is_alive():
                raise RuntimeError(f"the solver process did not answer within {waited:.0f} s "
                                   f"(exit code {self._proc.exitcode})")
        self._first = False
        try:
            status, fit, overlays = self._conn.recv()
        except EOFError:
            raise RuntimeError(f"the solver process ended (exit code {self._proc.exitcode})") from None
        if status != "ok":
            raise RuntimeError(f"in the solver process: {fit}")
        return fit, overlays

    def reset(self):
        self._conn.send(("reset", None))

    def set_profiles(self, profiles):
        self._conn.send(("profiles", list(profiles)))

    def close(self):
        try:
            self._conn.send(None)
        except (BrokenPipeError, OSError):
            pass
        self._proc.join(1.0)  # a child still starting up cannot read the request: do not wait for it
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(2.0)
        self._conn.close()
