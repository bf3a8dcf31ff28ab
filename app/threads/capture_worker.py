"""The capture worker: a thread that owns the capture and the tracker and hands the GUI finished frames.

It reads frame-sets at the source's real rate (files paced by their fps and looped; live cameras as fast as
they deliver), detects and solves each, draws the overlays and publishes the newest result as a
:class:`Packet`. The GUI pulls it on :attr:`CaptureWorker.frame_ready`; a new frame is signalled only once the
previous one was taken, so a busy GUI skips frames instead of queueing them. Camera faults arrive as status
(the capture layer keeps going without the camera); an exception in the worker is emitted as ``error`` and the
thread ends cleanly, never taking the app down.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass

from PyQt6.QtCore import QThread, pyqtSignal

from puppetcam.markers import default_profile
from puppetcam.model import default_intrinsics
from puppetcam.pipeline import FrameFit

from ..widgets.overlay import fit_picture, to_qimage
from .solver_process import Cancelled, LocalSolver, SolverProcess

log = logging.getLogger(__name__)


CATCH_UP_PERIODS = 4  # a file source this many frames late is caught up; further behind, its clock restarts


@dataclass(frozen=True)
class Packet:
    """One processed frame-set: index, source time, the cameras' pictures (QImage or None), the FrameFit,
    the capture status (CameraStatus per camera), the set's skew, the cameras' Intrinsics and ids, how
    many times the source has looped, and (``frames``) each camera's frame number in its source, which a shot
    taken of this frame-set keeps. ``captured_s``: when the frame-set was captured on the host's monotonic clock
    (a live camera's stamp of the set's oldest frame, taken as its grab returned; a file's: when its frames were
    read, a file having no grab), NaN when not known: the start of the app's latency (``puppetcam bench app``)."""

    index: int
    time_s: float
    pictures: tuple
    fit: FrameFit
    status: tuple
    skew_s: float
    cameras: tuple
    camera_ids: tuple
    loops: int
    images: tuple = ()  # the cameras' raw BGR frames (None where a camera had none), for colour calibration
    adopted: int = 0  # how many chosen poses (flipped limbs) the tracker had adopted before this frame
    limbs: tuple = ()  # the fit's per-limb depth configuration (puppetcam.solve.flips), () without a pose
    frames: tuple = ()  # each camera's frame number in its source (None where it had none): where a shot came from
    captured_s: float = float("nan")


class CaptureWorker(QThread):
    """Capture + detection + solving off the GUI thread.

    opener : a function returning (MultiCapture not yet open, Intrinsics list (None: guess from the first
        frame), camera ids), called at start and at each loop or seek (it must give a fresh capture)
    puppet : the puppet; profile : marker colour profile (default: the puppet's colours); camera_profiles :
        {camera id: ColourProfile}, colours learned for one camera, which it is tracked with instead
    loop : start files again when they end; pace : play files at their fps (False: as fast as possible)
    isolate : detect and solve in a separate process, so the solver never holds the GUI thread's GIL
    publisher : a started :class:`puppetcam.stream.Publisher`: every solved frame is streamed from this thread
        (it never blocks), with the cameras' ids so the world's reference camera is found
    """

    frame_ready = pyqtSignal()
    status_changed = pyqtSignal(object)  # tuple of CameraStatus, when a camera's state or reason changes
    error = pyqtSignal(str)
    ended = pyqtSignal()

    def __init__(self, opener, puppet, *, profile=None, camera_profiles=None, loop=True, pace=True,
                 tracker_options=None, isolate=False, publisher=None, parent=None):
        super().__init__(parent)
        self.publisher = publisher
        self._opener = opener
        self.puppet = puppet
        self.profile = profile or default_profile(puppet)
        self.camera_profiles = dict(camera_profiles or {})
        self.isolate = bool(isolate)
        self._solver = None
        self._stuck_solver = None  # a solver process that would not end when the thread closed it
        self.loop = bool(loop)
        self.pace = bool(pace)
        self.tracker_options = dict(tracker_options or {})
        self._stop = threading.Event()
        self._paused = threading.Event()
        self._lock = threading.Lock()
        self._latest = None
        self._pending = False
        self._seek_to = None
        self._step_once = False
        self._reset = False
        self._adopt, self._adopt_asked, self._adopted = None, 0, 0
        self._new_profiles = False
        self._display_sizes = ()  # per camera (width, height) the view shows its picture at, or None
        self.frames_done = 0
        self.fps = float("nan")

    # --- control (from the GUI thread) ---------------------------------------------------------------------------
    def stop(self, wait_ms=10000):
        """Ask the thread to end and wait up to ``wait_ms`` for it and its solver process to be gone (the thread
        closes the process before it ends). True when both are gone (at once when the thread never ran); False, with
        a warning naming what would not stop, when they are not."""
        self._stop.set()
        self._paused.clear()
        if not self.wait(int(wait_ms)):
            log.warning("the capture thread did not stop within %.1f s of being asked", wait_ms / 1000)
            return False
        if self._stuck_solver is not None:
            log.warning("the capture thread stopped, but its solver process (pid %s) would not end",
                        self._stuck_solver.pid)
            return False
        return True

    def set_paused(self, paused):
        if paused:
            self._paused.set()
        else:
            self._paused.clear()

    @property
    def paused(self):
        return self._paused.is_set()

    def seek(self, index):
        """Go to frame-set ``index`` of a file source (processed even when paused)."""
        with self._lock:
            self._seek_to = max(0, int(index))
            self._step_once = True

    def adopt(self, result):
        """Track on from ``result`` (a pose the animator chose: a limb flipped) from the next frame; returns the
        count of adoptions asked for, which the packets solved after it carry in ``adopted``."""
        with self._lock:
            self._adopt = result
            self._adopt_asked += 1
            return self._adopt_asked

    def reset_tracker(self):
        """Solve the next frame cold (with one camera: fresh alternative poses)."""
        with self._lock:
            self._reset = True

    def set_profile(self, profile):
        """Detect with the colour profile ``profile`` from the next frame on (also after a loop or seek), in every
        camera without colours of its own."""
        self.set_profiles(profile, self.camera_profiles)

    def set_profiles(self, profile, camera_profiles):
        """Detect with ``camera_profiles`` ({camera id: ColourProfile}) in those cameras and with ``profile`` (None:
        the puppet's colours) in the others, from the next frame on."""
        with self._lock:
            self.profile = profile or default_profile(self.puppet)
            self.camera_profiles = dict(camera_profiles or {})
            self._new_profiles = True

    def profiles_for(self, camera_ids):
        """The profile each camera is tracked with, in ``camera_ids`` order."""
        with self._lock:
            return [self.camera_profiles.get(cid, self.profile) for cid in camera_ids]

    def set_display_sizes(self, sizes):
        """Per camera the (width, height) its view draws the picture at (None: full size). The pictures are
        scaled to it here, so the GUI thread's paint is a plain copy of pixels instead of a smooth scaling."""
        with self._lock:
            self._display_sizes = tuple(sizes)

    def take_latest(self):
        """The newest Packet (None before the first); allows the next frame_ready."""
        with self._lock:
            self._pending = False
            return self._latest

    # --- the thread ----------------------------------------------------------------------------------------------
    def run(self):
        try:
            self._run()
        except Cancelled:
            pass
        except Exception as exc:  # a worker error is shown, never a crash
            log.exception("capture worker failed")
            self.error.emit(f"{type(exc).__name__}: {exc}")
        finally:
            solver, self._solver = self._solver, None
            if solver is not None and not solver.close():
                self._stuck_solver = solver

    def _run(self):
        loops = 0
        skip_to = 0
        while not self._stop.is_set():
            multi, cams, ids = self._opener()
            with multi:
                outcome = self._play(multi, list(cams), tuple(ids), loops, skip_to)
            if outcome == "seek":
                with self._lock:
                    skip_to, self._seek_to = self._seek_to, None
                continue
            if outcome == "end":
                if self.loop and not multi.live:
                    loops += 1
                    skip_to = 0
                    continue
                self.ended.emit()
            return

    def _play(self, multi, cams, ids, loops, skip_to):
        period = 1.0 / multi.fps if (self.pace and not multi.live and multi.fps > 0) else 0.0
        next_t = time.monotonic()
        last_status = None
        t_rate, n_rate = time.monotonic(), 0
        first = True
        while not self._stop.is_set():
            with self._lock:
                if self._seek_to is not None:
                    return "seek"
                step_once, self._step_once = self._step_once, False
                reset, self._reset = self._reset, False
                adopt, self._adopt = self._adopt, None
                asked = self._adopt_asked
                new_profiles, self._new_profiles = self._new_profiles, False
            if reset and self._solver is not None:
                self._solver.reset()
            if adopt is not None and self._solver is not None and not reset:
                self._solver.adopt(adopt)
            self._adopted = asked
            if new_profiles and self._solver is not None:
                self._solver.set_profiles(self.profiles_for(ids))
            if self._paused.is_set() and not step_once:
                time.sleep(0.02)
                next_t = time.monotonic()
                continue
            fs = multi.read()
            while fs is not None and fs.index < skip_to and not self._stop.is_set():
                fs = multi.read()  # seeking: decode up to the frame sought without solving
            read_at = time.monotonic()
            if fs is None:
                return "end"
            states = tuple((s.state, s.reason) for s in fs.status)
            if states != last_status:  # a camera changed state (not just its counters)
                last_status = states
                self.status_changed.emit(fs.status)
            images = [None if f is None else f.image for f in fs.frames]
            if self._solver is None:
                if any(c is None for c, img in zip(cams, images) if img is None):
                    continue  # an uncalibrated camera's size is not known yet
                cams = [c if c is not None else default_intrinsics(img.shape[1], img.shape[0])
                        for c, img in zip(cams, images)]
                if self.isolate:
                    self._solver = SolverProcess(self.puppet, cams, self.profiles_for(ids), ids, self.tracker_options,
                                                 cancel=self._stop)
                else:
                    self._solver = LocalSolver(self.puppet, cams, self.profiles_for(ids), ids, self.tracker_options)
                self._cams = cams
            elif first:
                self._solver.reset()  # looped or sought: the previous pose says nothing about this frame
            first = False
            cams = self._cams
            times = [f.timestamp_s for f in fs.frames if f is not None]
            time_s = float(min(times)) if times else 0.0
            # live cameras stamp with the host's monotonic clock: the set is as old as its oldest frame
            captured_s = float(min(times)) if multi.live and times else read_at
            fit, overlays = self._solver.step(images, fs.index, time_s)
            if self.publisher is not None:
                self.publisher.camera_ids = ids
                self.publisher.publish_frame(fit)
            with self._lock:
                sizes = self._display_sizes
            pictures = tuple(None if o is None else to_qimage(fit_picture(o, sizes[c] if c < len(sizes) else None))
                             for c, o in enumerate(overlays))
            packet = Packet(fs.index, time_s, pictures, fit, fs.status, fs.skew_s, tuple(cams), ids, loops,
                            tuple(images), self._adopted, tuple(self._solver.limb_codes),
                            tuple(None if f is None else f.index for f in fs.frames), captured_s)
            self._publish(packet)
            n_rate += 1
            now = time.monotonic()
            if now - t_rate >= 1.0:
                self.fps, t_rate, n_rate = n_rate / (now - t_rate), now, 0
            if period:
                next_t += period
                delay = next_t - time.monotonic()
                if delay > 0:
                    self._stop.wait(delay)
                elif delay < -CATCH_UP_PERIODS * period:
                    # far behind (a stall, a seek): start the clock again rather than rush through frames;
                    # a few frames late are caught up, so a file plays at its real rate on average
                    next_t = time.monotonic()
        return "stop"

    def _publish(self, packet):
        with self._lock:
            self._latest = packet
            notify = not self._pending
            self._pending = True
            self.frames_done += 1
        if notify:
            self.frame_ready.emit()
