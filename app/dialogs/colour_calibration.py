"""Colour calibration: click each marker (guided, joint by joint) on a still frame, learn the marker hues with
:func:`puppetcam.markers.learn_profile`, and preview what the detector sees with the learned profile.

The dialog works on one camera's raw frame (taken when it opens, so the puppet need not hold still). A click
is mapped through the view's zoom and pan to an image pixel; a joint whose marker is hidden in this view can be
skipped (its colour keeps its hue, or takes the clicked hue of a joint sharing it). Learning and the preview
detection run on the GUI thread: they touch one frame and take a few milliseconds, once per click.
"""

from __future__ import annotations

import cv2
import numpy as np
from PyQt6.QtCore import QPointF, Qt, pyqtSignal
from PyQt6.QtWidgets import (QComboBox, QDialog, QDialogButtonBox, QFileDialog, QHBoxLayout, QLabel, QListWidget,
                             QPushButton, QVBoxLayout)

from puppetcam.markers import MarkerDetector, default_profile, learn_profile, save_profile

from ..widgets.camera_view import CameraView
from ..widgets.overlay import to_qimage
from .project_settings import use_profile


def widget_to_image(view, pos):
    """The image pixel (x, y) under widget position ``pos`` (QPointF) of a CameraView, through its zoom and pan;
    None when there is no image or the position is outside it."""
    rect = view.image_rect()
    if view.image is None or rect.width() <= 0 or not rect.contains(pos):
        return None
    s = rect.width() / view.image.width()
    return (pos.x() - rect.x()) / s, (pos.y() - rect.y()) / s


def image_to_widget(view, xy):
    """The widget position (QPointF) of image pixel ``xy`` in a CameraView (the inverse of widget_to_image)."""
    rect = view.image_rect()
    s = rect.width() / view.image.width()
    return QPointF(rect.x() + xy[0] * s, rect.y() + xy[1] * s)


def mask_picture(label_mask, profile):
    """The detector's label mask colourised (BGR uint8): each colour in its hue at full saturation, black for
    no colour."""
    lut = np.zeros((len(profile.colours) + 1, 3), np.uint8)
    for k, c in enumerate(profile.colours):
        hsv = np.array([[[int(c.hue_deg / 2.0) % 180, 255, 255]]], np.uint8)
        lut[k + 1] = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)[0, 0]
    return lut[np.asarray(label_mask)]


class PickView(CameraView):
    """A CameraView where a click (press and release within a few pixels) picks an image pixel; dragging still
    pans and the wheel zooms."""

    picked = pyqtSignal(float, float)

    def __init__(self, camera_id, parent=None):
        super().__init__(camera_id, parent)
        self._press_at = None
        self.marks = []  # (x, y) image pixels already clicked, drawn as rings

    def mousePressEvent(self, event):
        self._press_at = event.position()
        super().mousePressEvent(event)

    def mouseReleaseEvent(self, event):
        start, self._press_at = self._press_at, None
        super().mouseReleaseEvent(event)
        if start is None or event.button() != Qt.MouseButton.LeftButton:
            return
        d = event.position() - start
        if abs(d.x()) + abs(d.y()) <= 4:
            xy = widget_to_image(self, event.position())
            if xy is not None:
                self.picked.emit(*xy)

    def paintEvent(self, event):
        super().paintEvent(event)
        if self.image is None or not self.marks:
            return
        from PyQt6.QtGui import QColor, QPainter, QPen
        p = QPainter(self)
        p.setPen(QPen(QColor(255, 255, 255), 2))
        for xy in self.marks:
            p.drawEllipse(image_to_widget(self, xy), 7.0, 7.0)
        p.end()


class ColourCalibrationDialog(QDialog):
    """Guides the user through the puppet's markers on one camera's frame.

    images : {camera id: BGR uint8 frame}; puppet : the Puppet; base : the current ColourProfile.
    After ``exec()`` is accepted, :attr:`profile` is the learned profile (``base`` when nothing was clicked).
    ``inform(title, text)`` reports save errors (a message box by default).
    """

    def __init__(self, images, puppet, base, *, inform=None, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Calibrate colours")
        self.images = {cid: img for cid, img in images.items() if img is not None}
        if not self.images:
            raise ValueError("no camera has a frame to calibrate on")
        self.puppet = puppet
        self.base = base
        self.profile = base
        self.joints = tuple(puppet.marker_names)
        self.inform = inform or (lambda title, text: None)
        self.detection = None
        self.camera = QComboBox()
        self.camera.addItems(list(self.images))
        self.view = PickView(self.camera.currentText())
        self.mask_view = CameraView("detector mask")
        self.prompt = QLabel()
        self.prompt.setWordWrap(True)
        self.result_label = QLabel("")
        self.result_label.setWordWrap(True)
        self.list = QListWidget()
        self.skip_button = QPushButton("Skip (hidden in this view)")
        self.back_button = QPushButton("Back")
        self.save_button = QPushButton("Save profile...")
        self.buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel)
        self.buttons.button(QDialogButtonBox.StandardButton.Ok).setText("Use this profile")
        side = QVBoxLayout()
        for w in (QLabel("camera"), self.camera, self.prompt, self.list, self.skip_button, self.back_button,
                  self.result_label, self.save_button):
            side.addWidget(w)
        views = QVBoxLayout()
        views.addWidget(self.view, 3)
        views.addWidget(self.mask_view, 2)
        top = QHBoxLayout()
        top.addLayout(views, 3)
        top.addLayout(side, 1)
        outer = QVBoxLayout(self)
        outer.addLayout(top)
        outer.addWidget(self.buttons)
        self.view.picked.connect(self.pick)
        self.skip_button.clicked.connect(self.skip)
        self.back_button.clicked.connect(self.back)
        self.save_button.clicked.connect(lambda: self.save())
        self.camera.currentTextChanged.connect(self._camera_changed)
        self.buttons.accepted.connect(self.accept)
        self.buttons.rejected.connect(self.reject)
        self.resize(1100, 800)
        self._camera_changed(self.camera.currentText())

    # --- state ---------------------------------------------------------------------------------------------------
    @property
    def camera_id(self):
        return self.camera.currentText()

    @property
    def image(self):
        return self.images[self.camera_id]

    @property
    def current_joint(self):
        """The joint to click next, or None when every joint was clicked or skipped."""
        return self.joints[self._step] if self._step < len(self.joints) else None

    def _camera_changed(self, camera_id):
        """Clicks belong to one frame: a new camera starts the joints over."""
        self.positions = {}
        self._answers = []  # joint per step answered: (joint, (x, y) or None for skipped)
        self._step = 0
        self.view.camera_id = camera_id
        self.view.image = to_qimage(self.image)
        self.view.zoom, self.view.pan = 1.0, QPointF(0.0, 0.0)
        self._relearn()

    def _refresh(self):
        joint = self.current_joint
        if joint is None:
            self.prompt.setText(f"All markers done in {self.camera_id}. Check the mask, then use the profile.")
        else:
            self.prompt.setText(f"Click the <b>{joint}</b> marker in {self.camera_id} "
                                f"({self._step + 1} of {len(self.joints)}), or Skip if it is hidden in this view.")
        self.list.blockSignals(True)
        self.list.clear()
        for j, xy in self._answers:
            self.list.addItem(f"{j}: skipped" if xy is None else f"{j}: ({xy[0]:.0f}, {xy[1]:.0f})")
        self.list.blockSignals(False)
        self.skip_button.setEnabled(joint is not None)
        self.back_button.setEnabled(bool(self._answers))
        self.view.marks = list(self.positions.values())
        self.view.update()

    # --- steps ---------------------------------------------------------------------------------------------------
    def pick(self, x, y):
        """Record image pixel (x, y) for the current joint (refused, with the reason, when no marker colour is
        there) and move on."""
        joint = self.current_joint
        if joint is None:
            return False
        try:
            learn_profile(self.image, {joint: (x, y)}, base=self.base)
        except ValueError as exc:
            self.result_label.setText(f"<span style='color:#c00'>{exc}: click the marker's centre</span>")
            return False
        self.positions[joint] = (float(x), float(y))
        self._answers.append((joint, (float(x), float(y))))
        self._step += 1
        self._relearn()
        return True

    def skip(self):
        joint = self.current_joint
        if joint is not None:
            self._answers.append((joint, None))
            self._step += 1
            self._relearn()

    def back(self):
        if self._answers:
            joint, xy = self._answers.pop()
            self.positions.pop(joint, None)
            self._step -= 1
            self._relearn()

    def _relearn(self):
        """Learn from the clicks so far and show the detector's view of the frame with that profile."""
        self.profile = learn_profile(self.image, self.positions, base=self.base) if self.positions else self.base
        self.detection = MarkerDetector(self.profile, self.joints).detect(self.image)
        self.mask_view.image = to_qimage(mask_picture(self.detection.label_mask, self.profile))
        self.mask_view.caption = "what the detector sees"
        self.mask_view.update()
        found = int(self.detection.found.sum())
        missing = [j for j, f in zip(self.joints, self.detection.found) if not f]
        self.result_label.setText(f"the detector finds {found} of {len(self.joints)} markers"
                                  + (f" (not: {', '.join(missing)})" if missing else ""))
        self._refresh()

    def save(self, path=None):
        """Write the learned profile (asks for a file when ``path`` is None); returns the path or None."""
        if path is None:
            path, _ = QFileDialog.getSaveFileName(self, "Save colour profile", "colours.json", "*.json")
            if not path:
                return None
        try:
            save_profile(path, self.profile)
        except OSError as exc:
            self.inform("Cannot save", str(exc))
            return None
        self.result_label.setText(f"saved {path}")
        return path


def calibrate_colours(window, *, dialog_hook=None):
    """Tools > Calibrate colours: the dialog on the newest frame; on accept the tracker detects with the learned
    profile in the camera it was learned from (calibrate each camera in turn). ``dialog_hook(dialog)`` replaces ``exec()`` (tests click through the dialog, then accept or reject).
    Returns the profile taken, or None."""
    packet = window.packet
    if packet is None or not any(img is not None for img in packet.images):
        window.inform("Calibrate colours", "There is no camera frame to calibrate on yet.")
        return None
    images = dict(zip(packet.camera_ids, packet.images))
    project = window.document.project
    puppet = project.puppet
    base = window.worker.profile if window.worker is not None else (window.profile or default_profile(puppet))
    dialog = ColourCalibrationDialog(images, puppet, base, inform=window.inform, parent=window)
    if dialog_hook is not None:
        dialog_hook(dialog)
    else:
        dialog.exec()
    if dialog.result() != QDialog.DialogCode.Accepted.value:
        window.show_message("colour calibration cancelled")
        return None
    # the colours of this camera alone (each camera sees hues its own way); undoable, saved with the project
    use_profile(window, dialog.profile, f"learned colours ({dialog.camera_id})", camera_id=dialog.camera_id)
    window.show_message(f"tracking with the learned colours ({int(dialog.detection.found.sum())} of "
                        f"{len(dialog.joints)} markers found in {dialog.camera_id})")
    return dialog.profile
