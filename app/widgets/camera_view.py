"""One camera's view: the newest picture from the worker (frame + fit overlay), zoom (wheel) and pan (drag)."""

from __future__ import annotations

import math

from PyQt6.QtCore import QPointF, QRectF, Qt
from PyQt6.QtGui import QColor, QPainter
from PyQt6.QtWidgets import QSizePolicy, QWidget


class CameraView(QWidget):
    """Paints a QImage fitted to the widget, times ``zoom``, shifted by ``pan``; a caption line below it tells
    the camera's capture state, skew and dropped frames (red when the camera is away)."""

    def __init__(self, camera_id, parent=None):
        super().__init__(parent)
        self.camera_id = camera_id
        self.image = None
        self.caption = f"{camera_id}: waiting for frames"
        self.fault = ""
        self.source_size = None  # (width, height) of the camera's frames
        self.zoom = 1.0
        self.pan = QPointF(0.0, 0.0)
        self._drag_from = None
        self.paints = 0
        self.captured_s = math.nan  # when the picture shown was captured (host monotonic clock), NaN unknown
        self.setMinimumSize(160, 120)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)

    def set_picture(self, image, status=None, skew_s=math.nan, source_size=None, captured_s=math.nan):
        """Show ``image`` (a QImage, or None when this camera had no frame) with its CameraStatus; source_size :
        the camera's frame size (width, height), when the picture was scaled to :meth:`display_size`;
        captured_s : when its frame was captured (the host's monotonic clock)."""
        if image is not None:
            self.image = image
            self.captured_s = float(captured_s)
            self.source_size = tuple(source_size) if source_size is not None else (image.width(), image.height())
        if status is not None:
            self.fault = "" if status.state == "ok" else f"{status.state}: {status.reason}"
            skew = f"  skew {skew_s * 1000:.1f} ms" if math.isfinite(skew_s) else ""
            self.caption = (f"{self.camera_id}  frames {status.frames}  dropped {status.dropped}  "
                            f"missing {status.missing}{skew}")
        self.update()

    def image_rect(self):
        """Where the image is drawn, in widget coordinates."""
        if self.image is None:
            return QRectF()
        sw, sh = self.source_size or (self.image.width(), self.image.height())
        w, h = self.width(), max(1, self.height() - 18)
        s = min(w / sw, h / sh) * self.zoom
        iw, ih = sw * s, sh * s
        return QRectF((w - iw) / 2 + self.pan.x(), (h - ih) / 2 + self.pan.y(), iw, ih)

    def display_size(self, source_size):
        """The (width, height) the picture of a ``source_size`` frame is drawn at, unzoomed; None when zoomed
        (a zoomed view wants every pixel of the frame)."""
        if self.zoom != 1.0:
            return None
        sw, sh = source_size
        s = min(self.width() / sw, max(1, self.height() - 18) / sh)
        return max(1, round(sw * s)), max(1, round(sh * s))

    def paintEvent(self, event):
        p = QPainter(self)
        p.fillRect(self.rect(), QColor(20, 20, 20))
        if self.image is not None:
            rect = self.image_rect()
            if abs(rect.width() - self.image.width()) < 1.5 and abs(rect.height() - self.image.height()) < 1.5:
                p.drawImage(QPointF(round(rect.x()), round(rect.y())), self.image)  # already at its size: a copy
            else:
                p.setRenderHint(QPainter.RenderHint.SmoothPixmapTransform, self.zoom < 2.0)
                p.drawImage(rect, self.image)
        bar = QRectF(0, self.height() - 18, self.width(), 18)
        p.fillRect(bar, QColor(0, 0, 0, 200))
        p.setPen(QColor(230, 230, 230))
        p.drawText(bar.adjusted(4, 0, -4, 0), Qt.AlignmentFlag.AlignVCenter, self.caption)
        if self.fault:
            p.fillRect(QRectF(0, 0, self.width(), 24), QColor(160, 0, 0, 210))
            p.setPen(QColor(255, 255, 255))
            p.drawText(QRectF(4, 0, self.width() - 8, 24), Qt.AlignmentFlag.AlignVCenter,
                       f"{self.camera_id} {self.fault}")
        p.end()
        self.paints += 1

    def wheelEvent(self, event):
        factor = 1.25 if event.angleDelta().y() > 0 else 0.8
        new_zoom = min(20.0, max(0.2, self.zoom * factor))
        # keep the point under the cursor where it is
        c = QPointF(self.width() / 2, (self.height() - 18) / 2)
        pos = event.position()
        k = new_zoom / self.zoom
        self.pan = (pos - c) - (pos - c - self.pan) * k
        self.zoom = new_zoom
        self.update()

    def mousePressEvent(self, event):
        if event.button() == Qt.MouseButton.LeftButton:
            self._drag_from = event.position()

    def mouseMoveEvent(self, event):
        if self._drag_from is not None:
            self.pan += event.position() - self._drag_from
            self._drag_from = event.position()
            self.update()

    def mouseReleaseEvent(self, event):
        self._drag_from = None

    def mouseDoubleClickEvent(self, event):
        self.zoom, self.pan = 1.0, QPointF(0.0, 0.0)
        self.update()
