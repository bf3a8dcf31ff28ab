"""Automatic keys when the puppet holds still: every FrameFit the GUI shows goes through
:class:`puppetcam.pipeline.HoldKeys`; each hold it reports becomes a key at the playhead, made and pushed the way
Capture key makes one (the same key_from_fit and MainWindow.key_at_playhead: the document's undo stack, the
playhead advancing by the "advance" step).

HoldKeys names a hold by its best-fitting frame (``source_frames``); the key is built from that frame's FrameFit
(the last :data:`KEEP` fits are kept here, without their frames), in the project's world frame and with the chosen hypothesis, like a
captured key. A failed fit is never keyed: HoldKeys skips failed frames, and a key whose frame fails the fit
check (:func:`puppetcam.pipeline.review.assess` says BAD) is dropped with a message. A doubtful fit (WARN) is keyed, since
nobody is there to ask, with the check's text as the key's review note: the timeline flags it.
"""

from __future__ import annotations

from collections import deque

from puppetcam.pipeline import HoldKeys

from puppetcam.pipeline.fit_keys import key_from_fit
from puppetcam.pipeline.review import BAD, assess

KEEP = 900  # fits kept to find a hold's best frame (30 s at 30 fps; a longer hold is keyed from a later frame)


class AutoKeys:
    """window : the MainWindow (its document, timeline, step box, status panel). Off until enabled."""

    def __init__(self, window, *, tolerance=0.02, min_hold_s=0.3):
        self.window = window
        self.options = dict(tolerance=tolerance, min_hold_s=min_hold_s)
        self.enabled = False
        self.keys_made = 0
        self._reset()

    def _reset(self):
        self._holds = None
        self._fits = deque(maxlen=KEEP)
        self._last = None
        self._loops = None

    def set_enabled(self, on):
        self.enabled = bool(on)
        self._reset()
        self.window.show_message("auto key on hold: " + ("on" if on else "off"))

    def feed(self, packet):
        """One packet the GUI received; returns the keys inserted for it."""
        if not self.enabled or packet is None or packet is self._last:
            return []
        self._last = packet
        project = self.window.document.project
        if self._holds is None:
            ids = packet.camera_ids
            ref = ids.index(project.world.reference_camera) if project.world.reference_camera in ids else 0
            self._holds = HoldKeys(project.puppet, reference_camera=ref, **self.options)
        emitted = []
        if self._loops is not None and packet.loops != self._loops:
            emitted += self._holds.finish()  # the source started over: the hold at its end is over
        self._loops = packet.loops
        self._fits.append((packet.fit, packet.loops, packet.camera_ids))  # not the packet: it holds the frames
        emitted += self._holds.feed(packet.fit)
        made = []
        for hold in emitted:
            key = self._insert(hold.source_frames[0], packet.loops)
            if key is not None:
                made.append(key)
        return made

    def _fit_of(self, index, loops):
        """(FrameFit, camera ids) of the newest kept fit of frame ``index`` (preferring the current loop)."""
        for fit, fit_loops, camera_ids in reversed(self._fits):
            if fit.index == index and fit_loops <= loops:
                return fit, camera_ids
        return None

    def _insert(self, index, loops):
        w = self.window
        kept = self._fit_of(index, loops)
        if kept is None:
            w.show_message(f"auto key: frame {index} of the hold is no longer kept, no key")
            return None
        fit, camera_ids = kept
        verdict = assess(fit, w.document.project.puppet)
        if fit.failed or verdict.level == BAD:
            w.show_message(f"auto key: the fit of frame {index} is not usable, no key")
            return None
        t = w.timeline.playhead
        # nobody is there to ask: a doubtful fit is keyed, flagged for review on the timeline
        key = key_from_fit(fit, t, w.document.project.world, camera_ids, hypothesis=w.hypothesis, verdict=verdict)
        w.key_at_playhead(key)
        self.keys_made += 1
        doubt = f"; flagged for review: {verdict.text.splitlines()[0]}" if key.review else ""
        w.show_message(f"auto key at {t:.2f} s from held frame {index} (RMS {key.rms_px:.2f} px){doubt}")
        return key
