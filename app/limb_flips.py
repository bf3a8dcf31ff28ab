"""The window's per-limb flips of a one-camera fit: click a limb in the 3D view, press its number, or set
``ViewState.limbs`` from a script, and that limb's depth configuration cycles with the other limbs kept
(:class:`puppetcam.solve.flips.LimbFlipper`, about 1-3 ms on the GUI thread).

The flipped pose is sent to the solver (``CaptureWorker.adopt``) so the tracker goes on from it; until a packet
solved from it arrives (``Packet.adopted`` counts the adoptions), the flipped fit is what the window shows and
Capture keys. ``ViewState.limbs`` follows the live pose's configuration, read in the solver process per packet.
"""

from __future__ import annotations

from dataclasses import replace

from puppetcam.pipeline.fit_keys import chosen_result
from puppetcam.solve.flips import LimbFlipper


class LimbFlips:
    """Limb flipping for ``window`` (a MainWindow): its packet, worker, project, view state and 3D view."""

    def __init__(self, window):
        self.window = window
        self.flipped = None  # (adoptions asked, FrameFit with the flipped pose) until the tracker follows it
        self._syncing = False  # the window itself is setting ViewState.limbs: not a request to flip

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

    def sync(self, codes=None):
        """The view state's limbs follow the live pose: ``codes`` when known, else read here (no solve, ~1 ms)."""
        if codes is None:
            flipper, r = self.flipper()
            codes = () if flipper is None else flipper.codes(r)
        self._syncing = True
        try:
            self.window.view_state.limbs = codes
        finally:
            self._syncing = False

    def on_frame(self, packet):
        """A packet arrived: a flip the tracker has followed is its pose now; the limbs follow the packet's."""
        if self.flipped is not None and packet.adopted >= self.flipped[0]:
            self.flipped = None  # solved from the flipped pose: it carries the flip on
        if self.flipped is None:  # the packet's configuration (read in the solver), unless another pose is picked
            hyps = () if packet.fit.result is None else packet.fit.result.hypotheses
            self.sync(packet.limbs if self.window.hypothesis == 0 or len(hyps) <= 1 else None)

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
        w = self.window
        if w.view_state.shots is not None:
            w.show_message("limb flips are off while taking shots: another shot settles the limbs")
            return None
        flipper, r = self.flipper()
        if flipper is None or not 0 <= k < len(flipper.limbs):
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
