"""File > Open sources...: choose live cameras (with size, rate and pixel format), video files or a recorded
session, each camera with an optional intrinsics YAML; OK restarts the capture with them.

Everything that can be checked quickly is checked before the current capture is touched (a selection, the
files, the session manifest, the calibration files and their image size against the videos), so a mistake
is reported and the capture goes on. Cameras are not opened in the dialog (that takes seconds): OK restarts
the capture with them, and a camera that fails to open is then reported by name; the capture goes on with
the others and keeps retrying it (MultiCapture's ``allow_missing``), so plugging it in brings it back.
"""

from __future__ import annotations

from pathlib import Path

from PyQt6.QtCore import QObject, Qt, pyqtSignal
from PyQt6.QtGui import QAction
from PyQt6.QtWidgets import (QCheckBox, QComboBox, QDialog, QDialogButtonBox, QFileDialog, QFormLayout, QHBoxLayout,
                             QLineEdit, QPushButton, QSpinBox, QTableWidget, QTableWidgetItem, QTabWidget,
                             QVBoxLayout, QWidget)

from puppetcam.capture import DeviceMode, DeviceSource, list_cameras
from puppetcam.data import SAMPLES_DIR

from puppetcam.capture.source_checks import check_calibrations, check_session, check_videos
from puppetcam.pipeline.sources import SourceSpec

SIZES = ("640x480", "800x600", "1280x720", "1920x1080")
TABS = ("cameras", "files", "session")
_YAML_FILTER = "intrinsics (*.yaml *.yml)"


def _table(first_column):
    table = QTableWidget(0, 2)
    table.setHorizontalHeaderLabels([first_column, "calibration"])
    table.horizontalHeader().setStretchLastSection(True)
    table.setSelectionBehavior(QTableWidget.SelectionBehavior.SelectRows)
    table.setEditTriggers(QTableWidget.EditTrigger.NoEditTriggers)
    return table


def _buttons(*pairs):
    row = QHBoxLayout()
    for text, slot in pairs:
        button = QPushButton(text)
        button.clicked.connect(lambda checked=False, s=slot: s())
        row.addWidget(button)
    row.addStretch(1)
    return row


class SourcesDialog(QDialog):
    """probe() -> CameraInfo tuple (default :func:`puppetcam.capture.list_cameras`); inform(title, text)
    reports what is wrong with the choice. After OK, :attr:`spec` is the SourceSpec chosen."""

    def __init__(self, parent=None, *, probe=None, inform=None, samples_dir=SAMPLES_DIR):
        super().__init__(parent)
        self.setWindowTitle("Open sources")
        self.probe = probe or list_cameras
        self.inform = inform or (lambda title, text: None)
        self.samples_dir = Path(samples_dir)
        self.spec = None
        self.cameras_found = ()
        self.tabs = QTabWidget()
        self.tabs.addTab(self._cameras_tab(), "Live cameras")
        self.tabs.addTab(self._files_tab(), "Video files")
        self.tabs.addTab(self._session_tab(), "Recorded session")
        box = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel)
        box.accepted.connect(self.accept)
        box.rejected.connect(self.reject)
        layout = QVBoxLayout(self)
        layout.addWidget(self.tabs)
        layout.addWidget(box)
        self.resize(640, 360)
        self.refresh()

    # --- the three tabs ------------------------------------------------------------------------------------------
    def _cameras_tab(self):
        page = QWidget()
        self.camera_table = _table("camera")
        self.size_box = QComboBox()
        self.size_box.addItems(SIZES)
        self.fps_box = QSpinBox()
        self.fps_box.setRange(1, 240)
        self.fps_box.setValue(30)
        self.fps_box.setSuffix(" fps")
        self.mjpg_box = QCheckBox("MJPG (compressed: two cameras can share a USB bus)")
        self.mjpg_box.setChecked(True)
        form = QFormLayout()
        form.addRow("resolution", self.size_box)
        form.addRow("frame rate", self.fps_box)
        form.addRow("", self.mjpg_box)
        layout = QVBoxLayout(page)
        layout.addWidget(self.camera_table)
        layout.addLayout(_buttons(("Refresh", self.refresh), ("Calibration...", lambda: self._ask_calibration(
            self.camera_table)), ("No calibration", lambda: self._clear_calibration(self.camera_table))))
        layout.addLayout(form)
        return page

    def _files_tab(self):
        page = QWidget()
        self.file_table = _table("video (one per camera, in camera order)")
        layout = QVBoxLayout(page)
        layout.addWidget(self.file_table)
        layout.addLayout(_buttons(("Add...", self._ask_files), ("Remove", self.remove_selected_files),
                                  ("Calibration...", lambda: self._ask_calibration(self.file_table)),
                                  ("No calibration", lambda: self._clear_calibration(self.file_table))))
        return page

    def _session_tab(self):
        page = QWidget()
        self.session_edit = QLineEdit()
        self.session_edit.setPlaceholderText("a folder written by 'puppetcam record' (with session.json)")
        self.sample_box = QComboBox()
        self.sample_box.addItem("(bundled samples)")
        self.sample_box.addItems(self.samples())
        self.sample_box.activated.connect(self._pick_sample)
        browse = QPushButton("Browse...")
        browse.clicked.connect(lambda checked=False: self._ask_session())
        row = QHBoxLayout()
        row.addWidget(self.session_edit, 1)
        row.addWidget(browse)
        form = QFormLayout(page)
        form.addRow("session folder", row)
        form.addRow("or a sample", self.sample_box)
        return page

    # --- filling it in (the buttons call these; so do the tests) ----------------------------------------------
    def samples(self):
        """The bundled sample sessions' names."""
        if not self.samples_dir.is_dir():
            return []
        return sorted(p.name for p in self.samples_dir.iterdir() if (p / "session.json").is_file())

    def refresh(self):
        """List the cameras the probe finds (keeping the ticks and calibrations of those still there)."""
        old = {self._row_key(self.camera_table, r): (self.is_checked(r), self.calibration(self.camera_table, r))
               for r in range(self.camera_table.rowCount())}
        self.cameras_found = tuple(self.probe())
        self.camera_table.setRowCount(0)
        for info in self.cameras_found:
            checked, calib = old.get(info.device, (False, None))
            item = self._add_row(self.camera_table, info.label, info.device, calib)
            item.setFlags(item.flags() | Qt.ItemFlag.ItemIsUserCheckable)
            item.setCheckState(Qt.CheckState.Checked if checked else Qt.CheckState.Unchecked)

    def camera_labels(self):
        return [self.camera_table.item(r, 0).text() for r in range(self.camera_table.rowCount())]

    def check_camera(self, row, checked=True):
        self.tabs.setCurrentIndex(TABS.index("cameras"))
        state = Qt.CheckState.Checked if checked else Qt.CheckState.Unchecked
        self.camera_table.item(row, 0).setCheckState(state)

    def is_checked(self, row):
        return self.camera_table.item(row, 0).checkState() == Qt.CheckState.Checked

    def set_mode(self, size=None, fps=None, mjpg=None):
        if size is not None:
            self.size_box.setCurrentIndex(SIZES.index(size))
        if fps is not None:
            self.fps_box.setValue(int(fps))
        if mjpg is not None:
            self.mjpg_box.setChecked(bool(mjpg))

    def add_files(self, paths):
        self.tabs.setCurrentIndex(TABS.index("files"))
        for path in paths:
            self._add_row(self.file_table, str(path), str(path), None)

    def remove_selected_files(self):
        for row in sorted({i.row() for i in self.file_table.selectedIndexes()}, reverse=True):
            self.file_table.removeRow(row)

    def set_calibration(self, kind, row, path):
        """Camera ``row`` of ``kind`` ("cameras" or "files") is calibrated from ``path`` (None: no file)."""
        table = self.camera_table if kind == "cameras" else self.file_table
        table.item(row, 1).setText("" if path is None else str(path))

    def set_session(self, path):
        self.tabs.setCurrentIndex(TABS.index("session"))
        self.session_edit.setText(str(path))

    def show_spec(self, spec):
        """Start from ``spec`` (the window's current sources): its tab, files or ticked cameras and mode."""
        # calibration files only: a project's own intrinsics (no file) are not offered again
        calibrations = [c if isinstance(c, (str, Path)) else None for c in spec.calibrations] or \
            [None] * len(spec.paths or spec.devices)
        if spec.devices:
            self.tabs.setCurrentIndex(TABS.index("cameras"))
            rows = {self._row_key(self.camera_table, r): r for r in range(self.camera_table.rowCount())}
            for device, calib in zip(spec.devices, calibrations):
                if device in rows:
                    self.check_camera(rows[device])
                    self.set_calibration("cameras", rows[device], calib)
            mode = spec.mode(0)
            size = f"{mode.width}x{mode.height}" if mode.size else None
            self.set_mode(size if size in SIZES else None, mode.fps, mode.fourcc == "MJPG")
        elif spec.is_session:
            self.set_session(spec.paths[0])
        else:
            self.add_files(spec.paths)
            for row, calib in enumerate(calibrations):
                self.set_calibration("files", row, calib)

    def _add_row(self, table, text, key, calibration):
        row = table.rowCount()
        table.insertRow(row)
        item = QTableWidgetItem(text)
        item.setData(Qt.ItemDataRole.UserRole, key)
        table.setItem(row, 0, item)
        table.setItem(row, 1, QTableWidgetItem("" if calibration is None else str(calibration)))
        if table is self.file_table:  # the row is the camera
            table.setVerticalHeaderLabels([f"cam{r}" for r in range(table.rowCount())])
        return item

    @staticmethod
    def _row_key(table, row):
        return table.item(row, 0).data(Qt.ItemDataRole.UserRole)

    @staticmethod
    def calibration(table, row):
        text = table.item(row, 1).text()
        return text or None

    def _pick_sample(self, index):
        if index > 0:
            self.set_session(self.samples_dir / self.sample_box.itemText(index))

    def _ask_files(self):
        paths, _ = QFileDialog.getOpenFileNames(self, "Video files (one per camera)", "",
                                                "videos (*.avi *.mp4 *.mkv *.mov *.webm);;all files (*)")
        self.add_files(paths)

    def _ask_calibration(self, table):
        row = table.currentRow()
        if row < 0:
            self.inform("Calibration", "Select the camera to calibrate first.")
            return
        path, _ = QFileDialog.getOpenFileName(self, f"Calibration of {table.item(row, 0).text()}", "", _YAML_FILTER)
        if path:
            table.item(row, 1).setText(path)

    def _clear_calibration(self, table):
        if table.currentRow() >= 0:
            table.item(table.currentRow(), 1).setText("")

    def _ask_session(self):
        path = QFileDialog.getExistingDirectory(self, "Recorded session folder")
        if path:
            self.set_session(path)

    # --- the result ----------------------------------------------------------------------------------------------
    def chosen_spec(self):
        """The SourceSpec of the current tab; raises ValueError saying what is wrong (naming the file)."""
        kind = TABS[self.tabs.currentIndex()]
        if kind == "session":
            return SourceSpec(paths=(check_session(self.session_edit.text().strip()),))
        table = self.camera_table if kind == "cameras" else self.file_table
        rows = [r for r in range(table.rowCount()) if kind == "files" or self.is_checked(r)]
        if not rows:
            raise ValueError("No camera was found: connect one and press Refresh, or open files instead."
                             if kind == "cameras" and not table.rowCount() else
                             "Tick at least one camera." if kind == "cameras" else "Add at least one video file.")
        keys = [self._row_key(table, r) for r in rows]
        calibrations = tuple(self.calibration(table, r) for r in rows)
        if kind == "files":
            sizes = check_videos(keys)
            check_calibrations(calibrations, sizes)
            return SourceSpec(paths=tuple(keys), calibrations=calibrations if any(calibrations) else ())
        check_calibrations(calibrations)
        width, height = (int(v) for v in self.size_box.currentText().split("x"))
        mode = DeviceMode(width, height, float(self.fps_box.value()), "MJPG" if self.mjpg_box.isChecked() else None)
        return SourceSpec(devices=tuple(keys), calibrations=calibrations if any(calibrations) else (), modes=(mode,))

    def accept(self):
        try:
            self.spec = self.chosen_spec()
        except ValueError as exc:
            self.inform("Cannot open sources", str(exc))
            return
        super().accept()


class _OpenReport(QObject):
    """Carries the cameras that failed to open from the capture thread to the GUI thread."""

    failed = pyqtSignal(object)  # list of (device name, camera id, reason)


def reporting_opener(spec, report):
    """The worker's opener for ``spec`` that, the first time, opens the cameras and calls ``report`` with
    (device name, camera id, reason) for each that did not open (the capture starts without them)."""
    reported = []

    def opener():
        multi, cams, ids = spec.open()
        if spec.devices and not reported:
            reported.append(True)
            multi.open()  # the worker's ``with multi`` then finds it open
            failed = [(DeviceSource(d).name, s.camera_id, s.reason)
                      for d, s in zip(spec.devices, multi.status()) if s.state != "ok"]
            if failed:
                report(failed)
        return multi, cams, ids
    return opener


def start_sources(window, spec):
    """Restart the window's capture with ``spec``, reporting live cameras that do not open."""
    window.start_capture(spec, opener=reporting_opener(spec, window.sources_report.failed.emit))


def _report_failures(window, failures):
    lines = "\n".join(f"{name} ({cid}): {reason}" for name, cid, reason in failures)
    window.show_message(f"camera not opened: {failures[0][0]}: {failures[0][2]}")
    window.inform("Camera not opened", f"{lines}\n\nThe capture goes on with the other cameras and retries "
                                       f"{'this one' if len(failures) == 1 else 'these'} every second.")


def open_sources_dialog(window, *, probe=None):
    """File > Open sources...: show the dialog (window-modal, not blocking); OK restarts the capture."""
    dialog = SourcesDialog(window, probe=probe or window.camera_probe, inform=window.inform)
    if window.spec is not None:
        dialog.show_spec(window.spec)
    dialog.accepted.connect(lambda: start_sources(window, dialog.spec))
    dialog.open()
    return dialog


def install_sources(window, *, probe=None):
    """Add File > Open sources... to ``window`` (``window.actions["open_sources"]``)."""
    window.camera_probe = probe or list_cameras
    window.sources_report = _OpenReport(window)
    window.sources_report.failed.connect(lambda failures: _report_failures(window, failures))
    action = QAction("Open &sources...", window)
    action.triggered.connect(lambda checked=False: open_sources_dialog(window))
    file_menu = window.menu("&File")
    file_menu.insertAction(window.actions["save"], action)
    window.actions["open_sources"] = action
    return action
