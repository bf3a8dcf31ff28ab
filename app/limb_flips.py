"""The window's per-limb flips of a one-camera fit: click a limb in the 3D view, press its number, or set
``ViewState.limbs`` from a script, and that limb's depth configuration cycles with the other limbs kept
(:class:`puppetcam.solve.flips.LimbFlipper`, about 1-3 ms on the GUI thread).

The flipped pose is sent to the solver (``CaptureWorker.adopt``) so the tracker goes on from it; until a packet
solved from it arrives (``Packet.adopted`` counts the adoptions), the flipped fit is what the window shows and
Capture keys. ``ViewState.limbs`` follows the live pose's configuration, read in the solver process per packet.

The window's limb picker (app/widgets/limb_picker.py) shows every choice of every limb of the live pose; a click
on one sets that limb (:meth:`LimbFlips.pick`), so any configuration is at most one click per limb away.
"""

from __future__ import annotations

import time
from dataclasses import replace

from PyQt6.QtCore import QTimer

from puppetcam.pipeline.fit_keys import chosen_result
from puppetcam.solve.flips import LimbFlipper, has_depth_choices


# Packets redraw the picker's little figures at most this often: drawing every limb's choices took 2-3 ms of the
# GUI thread's ~12 ms per two-camera frame and ~5-10 ms of capture-to-paint latency (bench app, walk sample).
# A click, a number key or another picked pose redraws at once.
PICKER_INTERVAL_S = 0.2


class LimbFlips:
    """Limb flipping for ``window`` (a MainWindow): its packet, worker, project, view state and 3D view."""

    def __init__(self, window):
        self.window = window
        self.flipped = None  # (adoptions asked, FrameFit with the flipped pose) until the tracker follows it
        self._syncing = False  # the window itself is setting ViewState.limbs: not a request to flip
        self._picker_at = -PICKER_INTERVAL_S  # when the picker was last drawn (time.monotonic)
        self._picker_later = QTimer(window)  # the last packet of a burst is drawn too, once the interval is over
        self._picker_later.setSingleShot(True)
        self._picker_later.timeout.connect(self.refresh_picker)

    def reset(self):
        """Forget a flip not yet followed (a new project or a new worker, which counts adoptions from zero)."""
        self.flipped = None

    @property
    def live_fit(self):
        """The live FrameFit as shown and keyed: the packet's, or the flipped one until the tracker follows it."""
        if self.flipped is not None:
            return self.flipped[1]
        packet = self.window.packet
        return None if packet is None else packet.fit

    def flipper(self):
        """(LimbFlipper, SolveResult) of the live pose as picked, or (None, None) without a whole live pose."""
        w = self.window
        fit = self.live_fit
        r = None if fit is None else chosen_result(fit, w.hypothesis)
        if r is None or r.pose is None or any(v is None for v in r.views):
            return None, None
        return LimbFlipper(w.document.project.puppet, fit.points_px, w.packet.cameras), r

    def sync(self, codes=None, *, throttle=False):
        """The view state's limbs follow the live pose: ``codes`` when known, else read here (no solve, ~1 ms);
        with ``throttle`` (a packet) the picker is redrawn at most every PICKER_INTERVAL_S."""
        if codes is None:
            flipper, r = self.flipper()
            codes = () if flipper is None else flipper.codes(r)
        self._syncing = True
        try:
            self.window.view_state.limbs = codes
        finally:
            self._syncing = False
        self.refresh_picker(throttle=throttle)

    def refresh_picker(self, *, throttle=False):
        """The picker shows the live pose's choices (nothing without a one-camera depth choice: ~1-2 ms)."""
        picker = getattr(self.window, "limb_picker", None)
        if picker is None:
            return
        wait = self._picker_at + PICKER_INTERVAL_S - time.monotonic()
        if throttle and wait > 0:
            if not self._picker_later.isActive():
                self._picker_later.start(max(1, int(wait * 1000)))
            return
        self._picker_later.stop()
        self._picker_at = time.monotonic()
        fit = self.live_fit
        flipper, r = (None, None) if fit is None or not has_depth_choices(fit.points_px) else self.flipper()
        if flipper is None:
            picker.set_choices()
            return
        picker.set_choices([lb.name for lb in flipper.limbs],
                           [flipper.configurations(r, k) for k in range(len(flipper.limbs))], flipper.codes(r))

    def pick(self, k, code):
        """Set limb ``k`` of the live pose to configuration ``code`` (the picker's click), the others kept.
        Returns the new SolveResult, or None without a live pose."""
        flipper, r = self._live_limb(k)
        if flipper is None:
            return None
        try:
            new = flipper.flip(r, k, to=code)
        except ValueError as exc:
            self.window.show_message(f"cannot set the {flipper.limbs[k].name}: {exc}")
            return None
        return self._adopt(flipper, new, k)

    def _live_limb(self, k):
        """(LimbFlipper, SolveResult) of the live pose when limb ``k`` of it can be flipped, else (None, None)."""
        if self.window.view_state.shots is not None:
            self.window.show_message("limb flips are off while taking shots: another shot settles the limbs")
            return None, None
        flipper, r = self.flipper()
        if flipper is None or not 0 <= k < len(flipper.limbs):
            return None, None
        return flipper, r

    def on_frame(self, packet):
        """A packet arrived: a flip the tracker has followed is its pose now; the limbs follow the packet's."""
        if self.flipped is not None and packet.adopted >= self.flipped[0]:
            self.flipped = None  # solved from the flipped pose: it carries the flip on
        if self.flipped is None:  # the packet's configuration (read in the solver), unless another pose is picked
            hyps = () if packet.fit.result is None else packet.fit.result.hypotheses
            self.sync(packet.limbs if self.window.hypothesis == 0 or len(hyps) <= 1 else None, throttle=True)

    def on_view_change(self, change):
        """Another whole pose picked: its own configuration; limbs set by a script: flip the live pose to them."""
        if change.attribute == "hypothesis":
            self.sync()
        elif change.attribute == "limbs" and change.new and not self._syncing:
            flipper, r = self.flipper()
            if flipper is not None and len(change.new) == len(flipper.limbs) and change.new != flipper.codes(r):
                try:
                    new = flipper.configure(r, change.new)
                except ValueError as exc:
                    self.window.show_message(f"cannot set the limbs: {exc}")
                    return
                self._adopt(flipper, new)

    def flip(self, k, back=False):
        """Cycle limb ``k``'s depth configuration in the live pose (the other limbs kept); the tracker goes on
        from the flipped pose and Capture keys it. Returns the flipped SolveResult, or None without a live pose."""
        flipper, r = self._live_limb(k)
        if flipper is None:
            return None
        return self._adopt(flipper, flipper.flip(r, k, back=back), k)

    def _adopt(self, flipper, new, k=None):
        w = self.window
        flipped = replace(self.live_fit, result=new)
        asked = w.worker.adopt(new) if w.worker is not None else 0
        self.flipped = (max(asked, 1), flipped)
        w.view_state.hypothesis = 0
        self.sync()
        w.view3d.set_live(flipped)
        if k is not None:
            c = flipper.choices(new)[k]
            w.show_message(f"{c.limb.name}: {c.labels[c.code]} ({c.code + 1} of {c.n_choices})"
                           + (f"; {c.reason}" if c.reason else "")
                           + ("" if "no other" not in new.message else "; no other configuration fits"))
        return new
