"""Every depth choice of every limb drawn as a little figure: one click on a figure sets that limb.

One camera leaves each arm and leg up to four configurations with the same image
(:class:`puppetcam.solve.flips.LimbFlipper`). Cycling them costs up to three clicks a limb, twelve for the
figure; here they are all on show, a row per limb, so one click per limb that is wrong sets any
configuration: at most four clicks (one per limb) for any of the up to 256. Each figure is the limb seen from
above (the camera's x to the right, its depth upward, the camera below, marked by a small triangle): the
choices differ exactly in depth, which the camera's own view cannot show. The limb's current choice is
framed in orange. The number keys and clicks on the 3D view still cycle (app/limb_flips.py).
"""

from __future__ import annotations

import numpy as np
from PyQt6.QtCore import QPointF, QRectF, Qt, pyqtSignal
from PyQt6.QtGui import QColor, QPainter, QPen, QPolygonF
from PyQt6.QtWidgets import QSizePolicy, QWidget

CELL = 64  # pixels, square
LABEL_WIDTH = 78
MAX_CHOICES = 4
PAD = 8

BACKGROUND = QColor(38, 40, 46)  # as the alternatives: the light drawing reads on any theme
LIMB, ANCHOR, PICKED, FRAME, TEXT, CAMERA = (QColor(90, 200, 255), QColor(200, 200, 200), QColor(255, 170, 40),
                                             QColor(80, 84, 92), QColor(220, 220, 220), QColor(140, 140, 150))


class LimbPicker(QWidget):
    """The picker. ``picked(limb index, code)`` is emitted on a click on a choice other than the current one."""

    picked = pyqtSignal(int, int)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.names = ()
        self.configurations = ()
        self.codes = ()
        self.setSizePolicy(QSizePolicy.Policy.Preferred, QSizePolicy.Policy.Minimum)
        self.setMinimumSize(LABEL_WIDTH + MAX_CHOICES * CELL, CELL)
        self.setToolTip("Each limb's depth choices seen from above (the camera below): click one to set the limb")

    def set_choices(self, names=(), configurations=(), codes=()):
        """names : one per limb; configurations : per limb a tuple of (J, 3) camera-frame joints per choice
        (:meth:`LimbFlipper.configurations`); codes : per limb the current choice. Empty: nothing to pick."""
        if not (len(names) == len(configurations) == len(codes)):
            raise ValueError(f"names, configurations and codes must have one entry per limb, got {len(names)}, "
                             f"{len(configurations)} and {len(codes)}")
        self.names = tuple(names)
        self.configurations = tuple(tuple(np.asarray(c, dtype=float) for c in cs) for cs in configurations)
        self.codes = tuple(int(c) for c in codes)
        self.setMinimumHeight(max(1, len(self.names)) * CELL)
        self.update()

    def cell_rect(self, k, code):
        """Where choice ``code`` of limb ``k`` is drawn: QRectF."""
        return QRectF(LABEL_WIDTH + code * CELL, k * CELL, CELL, CELL)

    def cell_at(self, pos):
        """(limb index, code) of the figure at widget point ``pos``, or None."""
        x, y = pos.x() - LABEL_WIDTH, pos.y()
        if x < 0 or y < 0:
            return None
        k, code = int(y // CELL), int(x // CELL)
        if k >= len(self.configurations) or code >= len(self.configurations[k]):
            return None
        return k, code

    def mousePressEvent(self, event):
        hit = self.cell_at(event.position())
        if hit is not None and event.button() == Qt.MouseButton.LeftButton and hit[1] != self.codes[hit[0]]:
            self.picked.emit(*hit)
        super().mousePressEvent(event)

    def paintEvent(self, event):
        p = QPainter(self)
        p.setRenderHint(QPainter.RenderHint.Antialiasing)
        p.fillRect(self.rect(), BACKGROUND)
        if not self.names:
            p.setPen(TEXT)
            p.drawText(self.rect(), Qt.AlignmentFlag.AlignCenter, "no depth choices (one camera shows them)")
            return
        for k, (name, configs) in enumerate(zip(self.names, self.configurations)):
            p.setPen(TEXT)
            p.drawText(QRectF(2, k * CELL, LABEL_WIDTH - 4, CELL), Qt.AlignmentFlag.AlignVCenter, name)
            self._draw_limb(p, k, configs)
        p.end()

    def _draw_limb(self, p, k, configs):
        if not configs:
            return
        # one scale for all of a limb's choices, centred on its ball joint, so their differences show
        top = configs[0][0]
        extent = max(float(np.abs(c[:, [0, 2]] - top[[0, 2]]).max()) for c in configs)
        scale = (0.5 * CELL - PAD) / max(extent, 1e-6)
        for code, joints in enumerate(configs):
            rect = self.cell_rect(k, code)
            centre = rect.center()

            def at(X):
                # x right; depth (camera z, away from it) upward: the camera sits below the figure
                return QPointF(centre.x() + (X[0] - top[0]) * scale, centre.y() - (X[2] - top[2]) * scale)

            p.setPen(QPen(PICKED if code == self.codes[k] else FRAME, 2 if code == self.codes[k] else 1))
            p.drawRect(rect.adjusted(1, 1, -1, -1))
            p.setPen(QPen(CAMERA, 1))
            b = rect.bottom() - 3
            p.drawPolygon(QPolygonF([QPointF(centre.x(), b - 6), QPointF(centre.x() - 4, b), QPointF(centre.x() + 4, b)]))
            p.setPen(QPen(LIMB, 3))
            pts = [at(X) for X in joints]
            for a, c in zip(pts[:-1], pts[1:]):
                p.drawLine(a, c)
            p.setPen(QPen(ANCHOR, 5))
            p.drawPoint(pts[0])
            p.setPen(TEXT)
            p.drawText(rect.adjusted(3, 2, 0, 0), Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignTop, str(code + 1))
