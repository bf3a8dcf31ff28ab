"""Tools > Calibrate camera (ChArUco): collect board views from the live frames with feedback, calibrate, save the
OpenCV YAML and use it for the camera.

The dialog is not modal: the capture goes on and every frame the window shows (``window.packet_shown``) goes,
for the chosen camera, to a :class:`~app.threads.board_feedback.BoardFeedback` thread that detects the board in the
newest frame only. The GUI thread paints the result, keeps the views (:class:`~app.threads.board_feedback.ViewCollector`)
and runs nothing slower than a few comparisons. ``calibrate_views`` runs in a :class:`CalibrateThread`.

"Use for this camera" applies the saved file with :func:`app.tools.load_camera_calibration`; a result not saved
yet is written first to :func:`default_calibration_path` (beside the project, or in the autosave folder when the
project is untitled; asked for when there is neither).
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

from PyQt6.QtCore import Qt, QThread, pyqtSignal
from PyQt6.QtGui import QAction
from PyQt6.QtWidgets import (QCheckBox, QComboBox, QFileDialog, QHBoxLayout, QLabel, QProgressBar,
                             QPushButton, QVBoxLayout)

from puppetcam.calibration.board import BoardSpec, load_board_json
from puppetcam.calibration.intrinsics import calibrate_views
from puppetcam.calibration.yaml_io import save_calibration_result

from ..threads.board_feedback import BoardFeedback, ViewCollector
from ..widgets.board_picture import BoardPicture
from .calibration_files import load_camera_calibration
from .file_prompt import open_and_load
from .live_tool import LiveToolDialog, show_tool


def default_calibration_path(window, camera_id):
    """Where "Use for this camera" writes a result not saved yet: ``<project>.<camera>.calib.yaml`` beside a
    saved project, ``<autosave dir>/calibrations/<camera>-<UTC time>.calib.yaml`` for an untitled one, None
    (ask) when there is neither."""
    doc = window.document
    if doc.path is not None:
        return doc.path.with_name(f"{doc.path.stem}.{camera_id}.calib.yaml")
    if doc.autosave_dir is not None:
        stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%d-%H%M%S")
        return doc.autosave_dir / "calibrations" / f"{camera_id}-{stamp}.calib.yaml"
    return None


class CalibrateThread(QThread):
    """``calibrate_views`` off the GUI thread: ``succeeded(CalibrationResult)`` or ``failed(message)``."""

    succeeded = pyqtSignal(object)
    failed = pyqtSignal(str)

    def __init__(self, views, size, spec):
        super().__init__()
        self.views, self.size, self.spec = list(views), size, spec

    def run(self):
        try:
            result = calibrate_views(self.views, self.size, self.spec, warn=False)
        except ValueError as exc:  # too few views
            self.failed.emit(str(exc))
        except Exception as exc:  # cv2.error and the like: reported, never a crash
            self.failed.emit(f"{type(exc).__name__}: {exc}")
        else:
            self.succeeded.emit(result)


class CameraCalibrationDialog(LiveToolDialog):
    """Live ChArUco (or chessboard) calibration of one of ``window``'s cameras; see the module docstring.
    Closing it stops its threads (waiting for a calibration that is running)."""

    def __init__(self, window, *, board=None):
        super().__init__(window, "Calibrate camera")
        self.board = board or BoardSpec()
        self.collector = ViewCollector(self.board)
        self.latest = None  # the newest Detection of the chosen camera
        self._motion = float("nan")  # corner motion (px) from the detection before it
        self.result = None
        self.result_camera = None
        self.saved_path = None
        self._calibration = None
        self.feedback = BoardFeedback(self.board)
        self.feedback.detected.connect(self._on_detection)

        self.camera = QComboBox()
        self.board_label = QLabel(self.board.describe())
        self.board_button = QPushButton("Board...")
        self.picture = BoardPicture()
        self.status = QLabel("waiting for frames")
        self.guide = QLabel("")
        self.guide.setStyleSheet("font-weight: bold")
        self.views_bar = QProgressBar()
        self.views_bar.setRange(0, self.collector.recommended)
        self.views_bar.setFormat(f"%v of {self.collector.recommended} views")
        self.auto = QCheckBox("take views automatically")
        self.auto.setChecked(True)
        self.take_button = QPushButton("Take view")
        self.clear_button = QPushButton("Clear views")
        self.calibrate_button = QPushButton("Calibrate")
        self.busy = QProgressBar()
        self.busy.setRange(0, 0)
        self.busy.setVisible(False)
        self.result_label = QLabel("")
        self.result_label.setWordWrap(True)
        self.result_label.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        self.save_button = QPushButton("Save...")
        self.use_button = QPushButton("Use for this camera")
        self.close_button = QPushButton("Close")

        top = QHBoxLayout()
        for w in (QLabel("camera"), self.camera, QLabel("board"), self.board_label):
            top.addWidget(w)
        top.addStretch(1)
        top.addWidget(self.board_button)
        collect = QHBoxLayout()
        for w in (self.views_bar, self.auto, self.take_button, self.clear_button):
            collect.addWidget(w)
        calib = QHBoxLayout()
        for w in (self.calibrate_button, self.busy, self.save_button, self.use_button, self.close_button):
            calib.addWidget(w)
        outer = QVBoxLayout(self)
        outer.addLayout(top)
        outer.addWidget(self.picture, 1)
        for w in (self.status, self.guide):
            outer.addWidget(w)
        outer.addLayout(collect)
        outer.addLayout(calib)
        outer.addWidget(self.result_label)

        self.camera.currentTextChanged.connect(lambda _: self._restart_views())
        self.board_button.clicked.connect(lambda: self.choose_board())
        self.take_button.clicked.connect(self.take_view)
        self.clear_button.clicked.connect(self._restart_views)
        self.calibrate_button.clicked.connect(self.calibrate)
        self.save_button.clicked.connect(lambda: self.save())
        self.use_button.clicked.connect(lambda: self.use())
        self.close_button.clicked.connect(self.close)
        self._set_cameras(window.packet.camera_ids if window.packet is not None else ())
        self.follow_window()
        self.feedback.start()
        self.resize(900, 700)
        self._refresh()

    # --- state ---------------------------------------------------------------------------------------------------
    @property
    def camera_id(self):
        return self.camera.currentText()

    @property
    def _tag(self):
        return self.camera_id, self.board

    def _set_cameras(self, ids):
        if tuple(self.camera.itemText(i) for i in range(self.camera.count())) != tuple(ids):
            keep = self.camera_id
            self.camera.blockSignals(True)
            self.camera.clear()
            self.camera.addItems(list(ids))
            if keep in ids:
                self.camera.setCurrentText(keep)
            self.camera.blockSignals(False)
            if self.camera_id != keep:
                self._restart_views()

    def _restart_views(self):
        """A new camera, board or Clear: the views and the result start over."""
        self.collector = ViewCollector(self.board)
        self.latest = None
        self._motion = float("nan")
        self.result = self.result_camera = self.saved_path = None
        self.result_label.setText("")
        self.picture.show_detection(None, None)
        self._refresh()

    def set_board(self, spec):
        self.board = spec
        self.board_label.setText(spec.describe())
        self.feedback.set_board(spec)
        self._restart_views()

    def choose_board(self, path=None):
        """Board...: a board description (``puppetcam board`` JSON); asks for the file when ``path`` is None."""
        loaded = open_and_load(self.window_, load_board_json, path=path, parent=self, caption="Board description",
                               file_filter="board (*.json)", error_title="Cannot load board", name_file=False)
        if loaded is None:
            return False
        self.set_board(loaded[1])
        return True

    # --- live feedback -------------------------------------------------------------------------------------------
    def _on_packet(self, packet):
        if self._closed:
            return
        self._set_cameras(packet.camera_ids)
        c = packet.camera_ids.index(self.camera_id) if self.camera_id in packet.camera_ids else -1
        image = packet.images[c] if 0 <= c < len(packet.images) else None
        if image is not None:
            self.feedback.submit(image, packet.index, packet.loops, self._tag)

    def _on_detection(self, det):
        if self._closed or det.tag != self._tag:
            return  # a frame of the camera or board chosen before
        if self.collector.size is not None and det.size != self.collector.size:
            self._restart_views()  # the camera's image size changed: the views are of another picture
        previous, self.latest = self.latest, det
        if self.auto.isChecked():
            _, motion = self.collector.offer(det, previous)
        else:
            motion = self.collector.motion(det, previous)
        self._motion = motion
        self.picture.show_detection(det, self.collector.hit_grid())
        self._refresh()

    def take_view(self):
        """Take view: keep the newest detection's view whatever its novelty (refused without enough corners)."""
        if self.latest is None or not self.collector.add(self.latest):
            self.guide.setText("no board with enough corners in the last frame: no view taken")
            return False
        self.picture.show_detection(self.latest, self.collector.hit_grid())
        self._refresh(guide=False)
        return True

    def _refresh(self, guide=True):
        det, k = self.latest, len(self.collector)
        found = "no board found" if det is None or not det.view.n else f"board found: {det.view.n} corners"
        self.status.setText(f"{found} / views collected {k} / coverage {self.collector.coverage() * 100:.0f}%")
        if guide:
            self.guide.setText(self.collector.guidance(det, self._motion))
        self.views_bar.setValue(min(k, self.collector.recommended))
        running = self._calibration is not None
        self.calibrate_button.setEnabled(not running)
        self.save_button.setEnabled(self.result is not None and not running)
        self.use_button.setEnabled(self.result is not None and not running)

    # --- calibrating ---------------------------------------------------------------------------------------------
    def calibrate(self):
        """Calibrate: ``calibrate_views`` on the views taken, in a CalibrateThread; False when one is running."""
        if self._calibration is not None:
            return False
        self._calibration = CalibrateThread(self.collector.views, self.collector.size, self.board)
        self._calibration.succeeded.connect(lambda result, cam=self.camera_id: self._calibrated(result, cam))
        self._calibration.failed.connect(self._calibration_failed)
        self._calibration.finished.connect(self._calibration_ended)
        self.busy.setVisible(True)
        self.result_label.setText("calibrating...")
        self._calibration.start()
        self._refresh(guide=False)
        return True

    def _calibrated(self, result, camera_id):
        self.result, self.result_camera, self.saved_path = result, camera_id, None
        self.result_label.setText(f"{camera_id}: " + result.summary().replace("\n", "<br>"))

    def _calibration_failed(self, text):
        self.result_label.setText("calibration failed")
        self.window_.inform("Calibration failed", text)

    def _calibration_ended(self):
        self._calibration.wait()
        self._calibration = None
        self.busy.setVisible(False)
        self._refresh(guide=False)

    def save(self, path=None):
        """Save...: the result as OpenCV YAML (asks for the file when ``path`` is None); the path or None."""
        if self.result is None:
            self.window_.inform("Save calibration", "Calibrate first.")
            return None
        if path is None:
            path, _ = QFileDialog.getSaveFileName(self, "Save calibration", f"{self.result_camera}.calib.yaml",
                                                  "intrinsics (*.yaml *.yml)")
            if not path:
                return None
        try:
            save_calibration_result(path, self.result, camera_name=self.result_camera)
        except (OSError, ValueError) as exc:
            self.window_.inform("Cannot save calibration", f"{path}:\n{exc}")
            return None
        self.saved_path = Path(path)
        self.result_label.setText(self.result_label.text() + f"<br>saved {path}")
        return self.saved_path

    def use(self, path=None):
        """Use for this camera: save (to ``path``, the file saved before, or :func:`default_calibration_path`)
        and restart the capture with it. True when the capture restarted."""
        if self.result is None:
            self.window_.inform("Use calibration", "Calibrate first.")
            return False
        target = path or self.saved_path or default_calibration_path(self.window_, self.result_camera)
        if target is None or Path(target) != self.saved_path:
            target = self.save(target)
        if target is None:
            return False
        return load_camera_calibration(self.window_, self.result_camera, target)

    # --- closing -------------------------------------------------------------------------------------------------
    def _stop_work(self):
        """End the threads (a running calibration is waited for: it takes seconds)."""
        self.feedback.stop()
        if self._calibration is not None:
            self._calibration.wait()


def open_camera_calibration(window):
    """Tools > Calibrate camera: show the dialog (the one already open, or a new one); returns it."""
    return show_tool(window, "camera_calibration", lambda: CameraCalibrationDialog(window))


def install_camera_calibration(window, menu):
    """Add Tools > Calibrate camera (ChArUco)... to ``menu`` and ``window.actions["calibrate_camera"]``."""
    action = QAction("Calibrate camera (ChArUco)...", window)
    action.triggered.connect(lambda checked=False: open_camera_calibration(window))
    menu.addAction(action)
    window.actions["calibrate_camera"] = action
    return action
