"""The shots strip: the shots of the held pose taken so far, as thumbnails with their markers, and what to do next.

It draws the view state's ``shots`` (a :class:`puppetcam.shots.ShotSet`) and removes shots from it (click a
thumbnail and press Delete, or right-click it); the buttons ask the window to add a shot, key the shots or
clear them (``add_requested``, ``key_requested``, ``clear_requested``: the window owns the live frame and the
timeline). :meth:`set_advice` shows which limbs another shot would settle and the held-pose check's message.
"""

from __future__ import annotations

import numpy as np
from PyQt6.QtCore import QPointF, QRectF, Qt, pyqtSignal
from PyQt6.QtGui import QAction, QColor, QPainter, QPen
from PyQt6.QtWidgets import QHBoxLayout, QLabel, QMenu, QPushButton, QSizePolicy, QVBoxLayout, QWidget

from ..view_state import ViewState

THUMB_H = 64  # thumbnail height in pixels; the width follows each shot's image aspect
GAP = 6
_MOVED_STYLE = "color: #b36b00; font-weight: bold;"


class ShotThumbnails(QWidget):
    """The thumbnails: each shot's image frame (grey, at its camera's aspect) with its markers in the puppet's
    colours and the bones between them; the selected one framed in orange."""

    def __init__(self, puppet, state, parent=None):
        super().__init__(parent)
        self.puppet = puppet
        self.state = state
        self.selected = None  # index of the clicked shot
        self.paints = 0
        self.setFocusPolicy(Qt.FocusPolicy.ClickFocus)
        self.setMinimumHeight(THUMB_H + 22)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Fixed)
        self._colours = [QColor(self.puppet.joints[j].colour_hex) for j in puppet.marker_joints]
        row = {int(j): m for m, j in enumerate(puppet.marker_joints)}
        self._bones = [(row[puppet.joints[j].parent], m) for m, j in enumerate(puppet.marker_joints)
                       if puppet.joints[j].parent in row]
        self.setContextMenuPolicy(Qt.ContextMenuPolicy.DefaultContextMenu)

    @property
    def shots(self):
        return () if self.state.shots is None else self.state.shots.shots

    def rects(self):
        """One QRectF per shot: where its thumbnail is drawn."""
        out, x = [], 4.0
        for s in self.shots:
            w = THUMB_H * s.intrinsics.width / max(s.intrinsics.height, 1)
            out.append(QRectF(x, 4.0, w, THUMB_H))
            x += w + GAP
        return out

    def shot_at(self, pos):
        for i, r in enumerate(self.rects()):
            if r.contains(QPointF(pos)):
                return i
        return None

    def paintEvent(self, event):
        self.paints += 1
        p = QPainter(self)
        p.setRenderHint(QPainter.RenderHint.Antialiasing)
        if not self.shots:
            p.setPen(QColor(120, 120, 120))
            p.drawText(self.rect().adjusted(6, 0, 0, 0), Qt.AlignmentFlag.AlignVCenter,
                       "no shots: Shift+Space takes the cameras' frames as shots of a held pose")
            p.end()
            return
        for i, (s, r) in enumerate(zip(self.shots, self.rects())):
            p.fillRect(r, QColor(40, 40, 40))
            scale = r.height() / max(s.intrinsics.height, 1)
            pts = [None if not np.isfinite(q).all() else QPointF(r.x() + q[0] * scale, r.y() + q[1] * scale)
                   for q in s.points_px]
            p.setPen(QPen(QColor(200, 200, 200), 1))
            for a, b in self._bones:
                if pts[a] is not None and pts[b] is not None:
                    p.drawLine(pts[a], pts[b])
            p.setPen(Qt.PenStyle.NoPen)
            for q, colour in zip(pts, self._colours):
                if q is not None:
                    p.setBrush(colour)
                    p.drawEllipse(q, 2.2, 2.2)
            p.setBrush(Qt.BrushStyle.NoBrush)
            p.setPen(QPen(QColor(255, 140, 0) if i == self.selected else QColor(90, 90, 90), 2 if i == self.selected else 1))
            p.drawRect(r)
            p.setPen(QColor(30, 30, 30) if self.palette().window().color().lightness() > 128 else QColor(220, 220, 220))
            live = " live" if s.source is not None and s.source.live else ""
            p.drawText(QRectF(r.x(), r.bottom() + 2, r.width() + GAP, 16), Qt.AlignmentFlag.AlignLeft,
                       f"{i + 1} {s.camera_id}{live}")
        p.end()

    def mousePressEvent(self, event):
        self.selected = self.shot_at(event.position())
        self.update()

    def keyPressEvent(self, event):
        if event.key() in (Qt.Key.Key_Delete, Qt.Key.Key_Backspace) and self.selected is not None:
            self.remove(self.selected)
            return
        super().keyPressEvent(event)

    def contextMenuEvent(self, event):
        i = self.shot_at(event.pos())
        if i is None:
            return
        self.selected = i
        self.update()
        menu = QMenu(self)
        act = QAction(f"Remove shot {i + 1}", menu)
        act.triggered.connect(lambda: self.remove(i))
        menu.addAction(act)
        menu.exec(event.globalPos())

    def remove(self, index):
        """Take shot ``index`` out of the view state's set (the last one leaves shot mode)."""
        shots = self.state.shots
        if shots is None or not 0 <= index < len(shots):
            return
        self.state.shots = shots.without(index) if len(shots) > 1 else None
        self.selected = None


class ShotsStrip(QWidget):
    """The shot mode's panel: buttons, thumbnails, the advice and the held-pose check's message."""

    add_requested = pyqtSignal()
    key_requested = pyqtSignal()
    clear_requested = pyqtSignal()

    def __init__(self, puppet, *, state=None, parent=None):
        super().__init__(parent)
        self.state = state if state is not None else ViewState()
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        buttons = QHBoxLayout()
        self.add_button = QPushButton("Add shot (Shift+Space)")
        self.key_button = QPushButton("Key from shots (Space)")
        self.clear_button = QPushButton("Clear shots (Esc)")
        for b, signal in ((self.add_button, self.add_requested), (self.key_button, self.key_requested),
                          (self.clear_button, self.clear_requested)):
            b.setFocusPolicy(Qt.FocusPolicy.NoFocus)  # Space must reach the window's shortcut, not press a button
            b.clicked.connect(signal)
            buttons.addWidget(b)
        layout.addLayout(buttons)
        self.thumbnails = ShotThumbnails(puppet, self.state)
        layout.addWidget(self.thumbnails)
        self.advice = QLabel("")
        self.advice.setWordWrap(True)
        self.held = QLabel("")
        self.held.setWordWrap(True)
        self.held.setStyleSheet(_MOVED_STYLE)
        layout.addWidget(self.advice)
        layout.addWidget(self.held)
        self._unsubscribe = self.state.subscribe(self._on_state)
        self._follow()

    def _on_state(self, change):
        if change.attribute == "shots":
            self._follow()

    def _follow(self):
        on = self.state.shots is not None
        self.key_button.setEnabled(on)
        self.clear_button.setEnabled(on)
        if not on:
            self.thumbnails.selected = None
            self.set_advice("", "")
        self.thumbnails.update()

    def set_advice(self, advice, held):
        """``advice``: whether another shot would help; ``held``: the held-pose check's message ("" when the pose
        was held)."""
        if self.advice.text() != advice:
            self.advice.setText(advice)
        if self.held.text() != held:
            self.held.setText(held)
        self.held.setVisible(bool(held))

    def detach(self):
        self._unsubscribe()
