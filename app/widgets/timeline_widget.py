"""The timeline: a time ruler with the keys as ticks, the playhead, playback, and key editing.

Click on the ruler to scrub; click a key to select it (Shift adds), drag it to retime (one MoveKeys on the undo
stack when the mouse is released; the document is untouched while dragging); Ctrl+drag a selected key to
stretch or squeeze the selection's span about its first key (one ScaleRange: the keys after the span move with
its end); Delete removes the selection; the wheel zooms the ruler about the cursor (Shift+wheel pans).
Play/pause/loop at the project fps. A key with a review note has an orange mark; hovering a key tells its fit.
"""

from __future__ import annotations

import math
import time

from PyQt6.QtCore import QEvent, QPointF, QRectF, Qt, QTimer, pyqtSignal
from PyQt6.QtGui import QColor, QPainter, QPen, QPolygonF
from PyQt6.QtWidgets import QMenu, QToolTip, QWidget

from puppetcam.timeline import INTERPOLATIONS, DeleteKeys, MoveKeys, ReplaceKey, ScaleRange, SetInterpolation

from ..view_state import ViewState

_MODE_COLOURS = {"stepped": QColor(220, 80, 80), "linear": QColor(90, 170, 255), "smooth": QColor(250, 200, 60)}
HIT_PX = 6
MIN_SCALE = 0.05  # a squeeze never collapses a span below this fraction of its length
POOR_RMS_PX = 2.0


class TimelineWidget(QWidget):
    """Takes the project's timeline and ``push(command)`` (does a core command through the undo stack;
    raises ValueError when it cannot apply), and the :class:`app.view_state.ViewState` it shows and edits
    (playhead, selection, loop; a new one when None). Emits ``playhead_moved(float)``, ``selection_changed()``
    (both following the view state's events, whoever changed it) and ``message(str)``."""

    playhead_moved = pyqtSignal(float)
    message = pyqtSignal(str)
    selection_changed = pyqtSignal()

    def __init__(self, timeline, push, *, fps=30.0, state=None, parent=None):
        super().__init__(parent)
        self.timeline = timeline
        self.push = push
        self.fps = float(fps)
        self.state = ViewState() if state is None else state
        self.view_start, self.view_span = -0.2, 5.0
        self._drag = None  # ["keys", x0, dt], ["scale", x0, dt, anchor_s, grabbed_s] or ["scrub"]
        self._play_timer = QTimer(self)
        self._play_timer.timeout.connect(self._tick)
        self.set_fps(fps)
        self._play_clock = None
        self.setMinimumHeight(70)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self._unsubscribe = timeline.subscribe(self._timeline_changed)
        self._unsubscribe_state = self.state.subscribe(self._state_changed)

    def detach(self):
        self._play_timer.stop()
        self._unsubscribe()
        self._unsubscribe_state()

    # --- the view state ------------------------------------------------------------------------------------------
    @property
    def playhead(self):
        return self.state.playhead

    @property
    def selected(self):
        """The selected keys' times (a frozenset; assigning sets the view state's selection)."""
        return self.state.selected

    @selected.setter
    def selected(self, times):
        self.state.selected = times

    @property
    def loop(self):
        return self.state.loop

    @loop.setter
    def loop(self, on):
        self.state.loop = on

    def _state_changed(self, change):
        if change.attribute == "playhead":
            t = change.new
            if not self.view_start <= t <= self.view_start + self.view_span:
                self.view_start = t - 0.1 * self.view_span
            self.update()
            self.playhead_moved.emit(t)
        elif change.attribute == "selected":
            self.update()
            self.selection_changed.emit()
        else:
            self.update()

    # --- coordinates ---------------------------------------------------------------------------------------------
    def x_of(self, t):
        return (t - self.view_start) / self.view_span * max(1, self.width())

    def t_of(self, x):
        return self.view_start + x / max(1, self.width()) * self.view_span

    def set_fps(self, fps):
        """The project frame rate: playback ticks and snapping follow it."""
        self.fps = float(fps)
        self._play_timer.setInterval(max(1, round(1000 / self.fps)))
        self.update()

    def snap(self, t):
        return max(0.0, round(t * self.fps) / self.fps)

    def key_at(self, x):
        """Index of the key whose tick is within HIT_PX of ``x`` (the nearest), or None."""
        best, best_d = None, HIT_PX + 1
        for i, t in enumerate(self.timeline.times):
            d = abs(self.x_of(t) - x)
            if d < best_d:
                best, best_d = i, d
        return best if best_d <= HIT_PX else None

    def selected_indices(self):
        out = [self.timeline.index_at(t) for t in self.selected]
        return sorted(i for i in out if i is not None)

    # --- model events --------------------------------------------------------------------------------------------
    def _timeline_changed(self, change):
        # a moved or scaled key stays selected: both keep the keys' order, so the n-th removed time became the
        # n-th added one
        if change.kind in ("move", "scale") and len(change.removed_times) == len(change.added_times):
            moved = dict(zip(sorted(change.removed_times), sorted(change.added_times)))
            self.selected = {moved.get(t, t) for t in self.selected}
        self.selected = {t for t in self.selected if self.timeline.index_at(t) is not None}
        self.update()

    # --- playhead and playback -----------------------------------------------------------------------------------
    def set_playhead(self, t):
        self.state.playhead = max(0.0, float(t))  # the view state's event scrolls, repaints and emits

    @property
    def playing(self):
        return self._play_timer.isActive()

    def set_playing(self, playing):
        if playing and len(self.timeline) >= 1:
            self._play_clock = (time.monotonic(), self.playhead)
            self._play_timer.start()
        else:
            self._play_timer.stop()

    def _tick(self):
        t0, p0 = self._play_clock
        t = p0 + (time.monotonic() - t0)
        end = self.timeline.times[-1] if len(self.timeline) else 0.0
        start = self.timeline.times[0] if len(self.timeline) else 0.0
        if t > end:
            if not self.loop or end <= start:
                self.set_playhead(end)
                self.set_playing(False)
                return
            t = start + (t - start) % (end - start)
            self._play_clock = (time.monotonic(), t)
        self.set_playhead(self.snap(t))

    def jump_key(self, direction):
        """Move the playhead to the previous (-1) or next (+1) key."""
        times = self.timeline.times
        cand = times[times < self.playhead - 1e-6] if direction < 0 else times[times > self.playhead + 1e-6]
        if len(cand):
            self.set_playhead(float(cand[-1] if direction < 0 else cand[0]))

    # --- editing -------------------------------------------------------------------------------------------------
    def _push(self, command):
        try:
            self.push(command)
        except ValueError as exc:
            self.message.emit(f"cannot {command.text}: {exc}")
            return False
        return True

    def delete_selected(self):
        idx = self.selected_indices()
        if idx:
            self._push(DeleteKeys(idx))

    def set_interpolation(self, mode):
        idx = self.selected_indices()
        if idx:
            self._push(SetInterpolation(idx, mode))

    def scale_selected(self, factor, anchor_s=None):
        """Stretch (factor > 1) or squeeze the span of the selected keys about ``anchor_s`` (default its first
        key); keys after the span keep their spacing and move with its end (:class:`ScaleRange`)."""
        times = [float(self.timeline.times[i]) for i in self.selected_indices()]
        if len(times) < 2:
            self.message.emit("select two keys or more to scale their span")
            return False
        start = min(times) if anchor_s is None else anchor_s
        ok = self._push(ScaleRange(start, max(times), max(MIN_SCALE, float(factor))))
        if ok:
            self.message.emit(f"scaled {len(times)} keys by {factor:.3g}")
        return ok

    def mark_reviewed(self):
        """Clear the review note of the selected keys (one undoable edit per key)."""
        done = 0
        for i in self.selected_indices():
            key = self.timeline[i]
            if key.review and self._push(ReplaceKey(i, key.replace(review=""))):
                done += 1
        self.message.emit(f"{done} key(s) marked reviewed" if done else "no selected key has a review note")
        return done

    def _scale_factor(self, drag):
        _, _, dt, anchor, grabbed = drag
        target = self.snap(grabbed + dt)
        return max(MIN_SCALE, (target - anchor) / (grabbed - anchor))

    def _shown_time(self, t):
        """Where key time ``t`` is drawn during a drag (what the edit will do on release)."""
        drag = self._drag
        if drag is None or drag[0] == "scrub":
            return t
        if drag[0] == "keys":
            return t + drag[2] if t in self.selected else t
        anchor, end, factor = drag[3], max(self.selected), self._scale_factor(drag)
        if t < anchor:
            return t
        return anchor + (t - anchor) * factor if t <= end else t + (end - anchor) * (factor - 1.0)

    def select(self, times, *, add=False):
        self.selected = (self.selected if add else frozenset()) | set(times)

    # --- mouse and keys ------------------------------------------------------------------------------------------
    def mousePressEvent(self, event):
        if event.button() != Qt.MouseButton.LeftButton:
            return
        x = event.position().x()
        i = self.key_at(x)
        if i is not None:
            t = float(self.timeline.times[i])
            add = bool(event.modifiers() & Qt.KeyboardModifier.ShiftModifier)
            if t not in self.selected:
                self.select([t], add=add)
            anchor = min(self.selected)
            if event.modifiers() & Qt.KeyboardModifier.ControlModifier and t > anchor and len(self.selected) > 1:
                self._drag = ["scale", x, 0.0, anchor, t]
            else:
                self._drag = ["keys", x, 0.0]
        else:
            if not event.modifiers() & Qt.KeyboardModifier.ShiftModifier:
                self.select([])
            self._drag = ["scrub"]
            self.set_playhead(self.snap(self.t_of(x)))

    def mouseMoveEvent(self, event):
        if self._drag is None:
            return
        x = event.position().x()
        if self._drag[0] == "scrub":
            self.set_playhead(self.snap(self.t_of(x)))
        else:
            self._drag[2] = (x - self._drag[1]) / max(1, self.width()) * self.view_span
            self.update()

    def mouseReleaseEvent(self, event):
        drag, self._drag = self._drag, None
        if drag is not None and drag[0] == "scale":
            factor = self._scale_factor(drag)
            if abs(factor - 1.0) > 1e-9:
                self.scale_selected(factor, drag[3])
            self.update()
            return
        if drag is None or drag[0] != "keys":
            return
        idx = self.selected_indices()
        times = self.timeline.times
        new = [self.snap(times[i] + drag[2]) for i in idx]
        if idx and any(abs(n - times[i]) > 1e-9 for n, i in zip(new, idx)):
            self._push(MoveKeys(idx, new))
        self.update()

    def wheelEvent(self, event):
        dy = event.angleDelta().y()
        if event.modifiers() & Qt.KeyboardModifier.ShiftModifier:
            self.view_start -= math.copysign(0.1 * self.view_span, dy)
        else:
            t = self.t_of(event.position().x())
            k = 0.8 if dy > 0 else 1.25
            self.view_span = min(600.0, max(0.2, self.view_span * k))
            self.view_start = t - (t - self.view_start) * k
        self.update()

    def keyPressEvent(self, event):
        if event.key() in (Qt.Key.Key_Delete, Qt.Key.Key_Backspace):
            self.delete_selected()
        else:
            super().keyPressEvent(event)

    def contextMenuEvent(self, event):
        i = self.key_at(event.pos().x())
        if i is not None and float(self.timeline.times[i]) not in self.selected:
            self.select([float(self.timeline.times[i])])
        if not self.selected:
            return
        menu = QMenu(self)
        for mode in INTERPOLATIONS:
            menu.addAction(f"Interpolation: {mode}", lambda m=mode: self.set_interpolation(m))
        menu.addAction("Delete", self.delete_selected)
        if any(self.timeline[i].review for i in self.selected_indices()):
            menu.addAction("Mark reviewed", self.mark_reviewed)
        menu.exec(event.globalPos())

    def describe_key(self, i):
        """The tooltip of key ``i``: its time, mode, fit and review note."""
        k = self.timeline[i]
        rms = f"RMS {k.rms_px:.2f} px" if math.isfinite(k.rms_px) else "hand-made"
        text = f"{k.time_s:.3f} s  (frame {round(k.time_s * self.fps)})  {k.interpolation}  {rms}"
        return text + (f"\nreview: {k.review}" if k.review else "")

    def event(self, event):
        if event.type() == QEvent.Type.ToolTip:
            i = self.key_at(event.pos().x())
            if i is None:
                QToolTip.hideText()
            else:
                QToolTip.showText(event.globalPos(), self.describe_key(i), self)
            return True
        return super().event(event)

    # --- painting ------------------------------------------------------------------------------------------------
    def _tick_step(self):
        for step in (0.1, 0.25, 0.5, 1, 2, 5, 10, 30, 60):
            if self.x_of(step) - self.x_of(0) >= 60:
                return step
        return 120

    def paintEvent(self, event):
        p = QPainter(self)
        p.setRenderHint(QPainter.RenderHint.Antialiasing)
        w, h = self.width(), self.height()
        p.fillRect(self.rect(), QColor(45, 45, 50))
        p.fillRect(QRectF(0, 0, w, 18), QColor(60, 60, 66))
        step = self._tick_step()
        t = math.floor(max(0.0, self.view_start) / step) * step
        p.setPen(QColor(170, 170, 170))
        while t <= self.view_start + self.view_span:
            x = self.x_of(t)
            p.drawLine(QPointF(x, 12), QPointF(x, 18))
            p.drawText(QPointF(x + 2, 11), f"{t:g}s")
            t += step
        mid = 18 + (h - 18) / 2
        for k in self.timeline.keys:
            sel = k.time_s in self.selected
            x = self.x_of(self._shown_time(k.time_s))
            colour = _MODE_COLOURS[k.interpolation]
            p.setPen(QPen(QColor(255, 255, 255) if sel else QColor(20, 20, 20), 2 if sel else 1))
            p.setBrush(colour)
            p.drawPolygon(QPolygonF([QPointF(x, mid - 8), QPointF(x + 6, mid), QPointF(x, mid + 8),
                                     QPointF(x - 6, mid)]))
            if math.isfinite(k.rms_px) and k.rms_px > POOR_RMS_PX:
                p.setBrush(QColor(230, 30, 30))
                p.drawEllipse(QPointF(x, mid + 13), 3, 3)
            if k.review:  # an orange flag above the key: look at this one
                p.setBrush(QColor(255, 150, 0))
                p.drawPolygon(QPolygonF([QPointF(x - 4, mid - 19), QPointF(x + 4, mid - 19), QPointF(x, mid - 11)]))
        x = self.x_of(self.playhead)
        p.setPen(QPen(QColor(255, 80, 80), 2))
        p.drawLine(QPointF(x, 0), QPointF(x, h))
        p.setPen(QColor(230, 230, 230))
        p.drawText(QPointF(4, h - 4), f"{self.playhead:.2f} s   {len(self.timeline)} keys   "
                                      f"{'playing' if self.playing else ''}")
        p.end()
