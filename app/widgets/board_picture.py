"""The camera calibration dialog's picture: the newest frame scaled to the widget (aspect kept), the coverage
grid of the views taken over it and the corners detected in it (QPainter only)."""

from __future__ import annotations

from PyQt6.QtCore import QPointF, QRectF, Qt
from PyQt6.QtGui import QColor, QFont, QPainter, QPen
from PyQt6.QtWidgets import QSizePolicy, QWidget


class BoardPicture(QWidget):
    """The newest frame scaled to the widget, the coverage grid over it (cells reached by the views taken in
    green) and the detected corners."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.detection = None
        self.hit = None  # (rows, cols) bool
        self.setMinimumSize(320, 240)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)

    def show_detection(self, detection, hit):
        self.detection, self.hit = detection, hit
        self.update()

    def image_rect(self):
        img = self.detection.picture
        s = min(self.width() / img.width(), self.height() / img.height())
        w, h = img.width() * s, img.height() * s
        return QRectF((self.width() - w) / 2, (self.height() - h) / 2, w, h)

    def paintEvent(self, event):
        p = QPainter(self)
        p.fillRect(self.rect(), QColor(20, 20, 20))
        if self.detection is None:
            p.setPen(QColor(220, 220, 220))
            p.drawText(self.rect(), Qt.AlignmentFlag.AlignCenter, "waiting for frames")
            p.end()
            return
        r = self.image_rect()
        p.setRenderHint(QPainter.RenderHint.SmoothPixmapTransform, True)
        p.drawImage(r, self.detection.picture)
        rows, cols = self.hit.shape
        cw, ch = r.width() / cols, r.height() / rows
        p.setPen(QPen(QColor(255, 255, 255, 70), 1))
        for i in range(rows):
            for j in range(cols):
                cell = QRectF(r.x() + j * cw, r.y() + i * ch, cw, ch)
                if self.hit[i, j]:
                    p.fillRect(cell, QColor(0, 200, 0, 60))
                p.drawRect(cell)
        view = self.detection.view
        s = r.width() / self.detection.picture.width()
        p.setRenderHint(QPainter.RenderHint.Antialiasing, True)
        p.setPen(QPen(QColor(255, 40, 200), 2))
        for x, y in view.image_points:
            p.drawEllipse(QPointF(r.x() + (float(x) + 0.5) * s, r.y() + (float(y) + 0.5) * s), 3.0, 3.0)
        if not view.n:
            p.setPen(QColor(255, 80, 80))
            p.setFont(QFont(p.font().family(), 14, QFont.Weight.Bold))
            p.drawText(r.adjusted(8, 8, -8, -8), Qt.AlignmentFlag.AlignTop, "no board found")
        p.end()
