"""Tools > Measure the puppet: a guided sequence of poses to hold, a live estimate of the puppet and cameras with
its uncertainty shrinking, then Save and Use.

The dialog is not modal: the capture goes on, and every packet the window shows (``window.packet_shown``) goes to
a :class:`~app.measure_poses.HoldTaker`; when the puppet has been held still long enough (or on Take pose) the
held frame-set (every camera's marker pixels, averaged over the hold) is taken and the guide moves to the next
pose (:data:`app.measure_poses.GUIDE`, drawn on the project's puppet by :class:`~app.widgets.pose_picture.PosePicture`).
From :data:`puppetcam.selfcal.MIN_POSE_SETS` frame-sets on, each take starts an estimate in an
:class:`~app.threads.selfcal_worker.EstimateThread` (warm from the last one; takes made while it runs wait for the
next): the table shows every bone length, marker offset, focal length and rig rotation with its standard
deviation, the history line how the uncertainty shrinks, and the advice what is still not fixed and which pose to
add. A failed estimate (too few poses, one pose repeated, markers missing) says what is missing and enables
nothing.

Save and Use writes the measured puppet (puppet file version 2), each camera's intrinsics and the rig
(:func:`app.measure_files.write_measurement`, all or none: a failed save changes no file), then, as one undoable
edit (:class:`puppetcam.project.measurement.UseMeasurement`), the project takes the puppet and the cameras and,
when asked, the keys solved again with them (:func:`puppetcam.pipeline.remeasure.resolve_keys`, in a thread);
the capture restarts with the new calibration files.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from PyQt6.QtGui import QAction
from PyQt6.QtWidgets import (QCheckBox, QDoubleSpinBox, QFileDialog, QHBoxLayout, QLabel, QProgressBar,
                             QPushButton, QVBoxLayout)

from puppetcam.pipeline.remeasure import resolve_keys
from puppetcam.selfcal import MIN_POSE_SETS, PuppetCalibrator, SelfcalError, SelfcalOptions

from ..measure_poses import GUIDE, HoldTaker
from ..threads.selfcal_worker import EstimateThread, JobThread
from ..widgets.estimate_view import EstimateView
from ..widgets.pose_picture import PosePicture
from .live_tool import LiveToolDialog, show_tool
from .measure_use import default_puppet_path, save_measurement, use_measurement


class MeasurePuppetDialog(LiveToolDialog):
    """The measuring wizard over ``window`` (a MainWindow); see the module docstring."""

    def __init__(self, window, *, options=None):
        super().__init__(window, "Measure the puppet")
        self.template = window.document.project.puppet
        self.options = options or SelfcalOptions(symmetric=False)
        self.taker = HoldTaker()
        self.points = []  # every frame-set taken: (points (C, M, 2) or (S, C, M, 2), coverage or None) each
        self.cameras = None  # the starting intrinsics (the first take's), and their ids
        self.camera_ids = None
        self.guide_index = 0
        self.done = set()  # guide poses taken
        self.result = None
        self.results = []  # every successful estimate, oldest first
        self.error = ""
        self.saved = None  # the MeasurementFiles of the last save
        self._calibrator = None
        self._pending = []  # frame-sets (as in points) not handed to the calibrator yet
        self._thread = None
        self._job = None
        self._again = False
        self._generation = 0  # estimates started before a start over or new options are ignored

        self.pictures = [PosePicture(self.template, g) for g in GUIDE]
        strip = QHBoxLayout()
        for pic in self.pictures:
            pic.setMinimumSize(64, 96)
            strip.addWidget(pic)
        self.big = PosePicture(self.template, GUIDE[0])
        self.big.setMinimumSize(220, 300)
        self.instruction = QLabel("")
        self.instruction.setWordWrap(True)
        self.instruction.setStyleSheet("font-size: 14pt; font-weight: bold")
        self.hold_label = QLabel("waiting for frames")
        self.count_label = QLabel("")
        self.auto = QCheckBox("take when held still")
        self.auto.setChecked(True)
        self.take_button = QPushButton("Take pose")
        self.skip_button = QPushButton("Skip pose")
        self.clear_button = QPushButton("Start over")
        self.symmetric = QCheckBox("left and right alike")
        self.symmetric.setToolTip("left and right bones share their lengths (a symmetric puppet)")
        self.symmetric.setChecked(self.options.symmetric)
        self.height_box = QDoubleSpinBox()
        self.height_box.setRange(0.0, 300.0)
        self.height_box.setDecimals(1)
        self.height_box.setSuffix(" cm")
        self.height_box.setSpecialValueText("template's")
        self.height_box.setToolTip("the puppet's height, if you measured it (sets the scale); else the template's")
        self.height_box.setValue(0.0 if self.options.height_m is None else self.options.height_m * 100)
        self.estimate_button = QPushButton("Estimate now")
        self.progress = QProgressBar()
        self.progress.setVisible(False)
        self.estimates = EstimateView()
        self.table, self.history, self.advice = self.estimates.table, self.estimates.history, self.estimates.advice
        self.resolve_box = QCheckBox("re-solve the keys made so far")
        self.resolve_box.setChecked(True)
        self.save_button = QPushButton("Save and Use...")
        self.close_button = QPushButton("Close")

        left = QVBoxLayout()
        left.addWidget(self.big, 1)
        left.addWidget(self.instruction)
        left.addWidget(self.hold_label)
        take = QHBoxLayout()
        for w in (self.auto, self.take_button, self.skip_button, self.clear_button):
            take.addWidget(w)
        left.addLayout(take)
        right = QVBoxLayout()
        opts = QHBoxLayout()
        for w in (self.symmetric, QLabel("height"), self.height_box, self.estimate_button):
            opts.addWidget(w)
        right.addLayout(opts)
        right.addWidget(self.count_label)
        right.addWidget(self.progress)
        right.addWidget(self.estimates, 1)
        save = QHBoxLayout()
        for w in (self.resolve_box, self.save_button, self.close_button):
            save.addWidget(w)
        right.addLayout(save)
        body = QHBoxLayout()
        body.addLayout(left, 2)
        body.addLayout(right, 3)
        outer = QVBoxLayout(self)
        outer.addLayout(strip)
        outer.addLayout(body, 1)

        self.take_button.clicked.connect(lambda: self.take_live())
        self.skip_button.clicked.connect(lambda: self.next_pose())
        self.clear_button.clicked.connect(lambda: self.start_over())
        self.estimate_button.clicked.connect(lambda: self.estimate())
        self.symmetric.toggled.connect(lambda _: self._options_changed())
        self.height_box.editingFinished.connect(self._options_changed)
        self.save_button.clicked.connect(lambda: self.save_and_use())
        self.close_button.clicked.connect(self.close)
        self.follow_window()
        self.resize(1100, 720)
        self._show_guide()
        self._refresh()

    # --- the guide -----------------------------------------------------------------------------------------------
    @property
    def guide(self):
        return GUIDE[self.guide_index]

    def _show_guide(self):
        self.big.set_guide(self.guide, done=self.guide_index in self.done, current=True)
        for k, pic in enumerate(self.pictures):
            pic.set_guide(GUIDE[k], done=k in self.done, current=k == self.guide_index)
        self.instruction.setText(f"Pose {self.guide_index + 1} of {len(GUIDE)}: {self.guide.text}")

    def next_pose(self):
        """The guide's next pose (the first not taken yet; round again when all were)."""
        n = len(GUIDE)
        for step in range(1, n + 1):
            k = (self.guide_index + step) % n
            if k not in self.done or len(self.done) == n:
                self.guide_index = k
                break
        self._show_guide()

    # --- taking frame-sets ---------------------------------------------------------------------------------------
    def _on_packet(self, packet):
        if self._closed or packet is None or packet.fit is None:
            return
        pts = np.asarray(packet.fit.points_px, dtype=float)
        if not self.auto.isChecked():
            return
        held = self.taker.feed(pts, float(packet.time_s), packet.fit.coverage)
        if held is not None:
            self.take(held, packet.cameras, packet.camera_ids, self.taker.coverage)
        else:
            seen = int(np.isfinite(pts[..., 0]).any(axis=0).sum())
            self.hold_label.setText(f"{seen} of {pts.shape[1]} markers seen; hold the pose still to take it")

    def take_live(self):
        """Take pose: the newest frame-set the window shows, whatever its stillness."""
        packet = self.window_.packet
        if packet is None or packet.fit is None:
            self.hold_label.setText("no frame yet: nothing to take")
            return False
        return self.take(packet.fit.points_px, packet.cameras, packet.camera_ids, packet.fit.coverage)

    def take(self, points_px, cameras=None, camera_ids=None, coverage=None):
        """Take one frame-set: ``points_px`` (C, M, 2) pixels (or (S, C, M, 2): shots of one held pose), NaN
        unseen; ``cameras`` / ``camera_ids`` its cameras (the first take's are kept; the others must match);
        ``coverage`` the detections' rim coverage, (C, M) (or (S, C, M)), optional.
        Moves the guide on and, from MIN_POSE_SETS takes on, starts an estimate. False when refused."""
        pts = np.asarray(points_px, dtype=float)
        if self.cameras is None:
            if cameras is None:
                raise ValueError("the first frame-set needs its cameras")
            self.cameras = tuple(cameras)
            self.camera_ids = tuple(camera_ids) if camera_ids is not None else tuple(
                f"cam{c}" for c in range(len(self.cameras)))
        elif camera_ids is not None and tuple(camera_ids) != self.camera_ids:
            self.hold_label.setText(f"not taken: the cameras changed ({', '.join(camera_ids)} instead of "
                                    f"{', '.join(self.camera_ids)}); start over to measure with them")
            return False
        M = len(self.template.marker_joints)
        if pts.shape[-3:] != (len(self.cameras), M, 2):
            self.hold_label.setText(f"not taken: a frame-set must be ({len(self.cameras)}, {M}, 2), got {pts.shape}")
            return False
        cov = None if coverage is None else np.asarray(coverage, dtype=float)
        if cov is not None and cov.shape != pts.shape[:-1]:
            cov = None  # coverage that does not fit the points only weighs them: the points are still taken
        self.points.append((pts, cov))
        self._pending.append((pts, cov))
        self.done.add(self.guide_index)
        self.hold_label.setText(f"taken: {self.guide.name}")
        self.next_pose()
        if len(self.points) >= MIN_POSE_SETS:
            self.estimate()
        self._refresh()
        return True

    def start_over(self):
        """Drop every frame-set and the estimate."""
        self._wait()
        self._generation += 1
        self._again = False
        self.points, self._pending, self.done = [], [], set()
        self.cameras = self.camera_ids = None
        self._calibrator = None
        self.result, self.results, self.error = None, [], ""
        self.taker.reset()
        self.guide_index = 0
        self._show_guide()
        self._show_result()
        self._refresh()

    # --- estimating ----------------------------------------------------------------------------------------------
    def _current_options(self):
        h = self.height_box.value()
        return dataclasses.replace(self.options, symmetric=self.symmetric.isChecked(),
                                   height_m=None if h <= 0 else h / 100)

    def _options_changed(self):
        try:
            options = self._current_options()
        except SelfcalError as exc:
            self._failed(str(exc))
            return
        if options == self.options:
            return
        self.options = options
        self._wait()
        self._generation += 1
        self._calibrator = None  # a new layout: every frame-set again
        self._pending = list(self.points)
        if len(self.points) >= MIN_POSE_SETS:
            self.estimate()

    @property
    def estimating(self):
        return self._thread is not None

    def estimate(self):
        """Estimate with every frame-set taken (in a thread; again after it when more came meanwhile). False when
        there is nothing to estimate from or the options are refused (the message says why)."""
        if self.estimating:
            self._again = True
            return True
        if self.cameras is None:
            self._failed(f"no poses taken yet: hold at least {MIN_POSE_SETS} different poses (10 to 30 is best)")
            return False
        if self._calibrator is None:
            try:
                self._calibrator = PuppetCalibrator(self.template, self.cameras, self.options)
            except SelfcalError as exc:
                self._failed(str(exc))
                return False
            self._pending = list(self.points)
        self._thread = EstimateThread(self._calibrator, self._pending)
        self._pending = []
        gen = self._generation
        self._thread.progress.connect(self._on_progress)
        self._thread.succeeded.connect(lambda r: self._estimated(r) if gen == self._generation else None)
        self._thread.failed.connect(lambda text: self._failed(text) if gen == self._generation else None)
        self._thread.finished.connect(self._estimate_ended)
        self.progress.setVisible(True)
        self.progress.setRange(0, 0)
        self.count_label.setText(f"{len(self.points)} poses taken; estimating...")
        self._thread.start()
        self._refresh()
        return True

    def _on_progress(self, stage, done, total):
        if total > 0:
            self.progress.setRange(0, total)
            self.progress.setValue(min(done, total))
            self.progress.setFormat(f"{stage} %v / %m")
        else:  # a fit's iterations: how many it takes is not known ahead
            self.progress.setRange(0, 0)  # Qt's busy bar
            self.progress.setFormat(f"{stage}, iteration {done}")

    def _estimated(self, result):
        self.result, self.error = result, ""
        self.results.append(result)
        self._show_result()

    def _failed(self, text):
        self.result, self.error = None, text
        self.estimates.show_error(text)
        self.save_button.setEnabled(False)

    def _estimate_ended(self):
        self._thread.wait()
        self._thread = None
        self.progress.setVisible(False)
        again, self._again = self._again or bool(self._pending), False
        if again and not self._closed:
            self.estimate()
        self._refresh()

    def _wait(self):
        """Let a running estimate end (its calibrator is not to be touched meanwhile)."""
        if self._thread is not None:
            self._thread.wait()
        if self._job is not None:
            self._job.wait()

    def _show_result(self):
        self.estimates.show_results(self.results if self.result is not None else [])
        if self.result is None and self.error:
            self.estimates.show_error(self.error)

    def _refresh(self):
        n = len(self.points)
        if not self.estimating:
            more = max(MIN_POSE_SETS - n, 0)
            self.count_label.setText(f"{n} poses taken" + (f"; {more} more before the first estimate" if more
                                                           else ""))
        busy = self.estimating or self._job is not None
        self.save_button.setEnabled(self.result is not None and not busy)
        self.estimate_button.setEnabled(not self.estimating)

    # --- save and use --------------------------------------------------------------------------------------------
    def save_and_use(self, path=None, *, resolve=None):
        """Save and Use: write the files (asks for the puppet file when ``path`` is None; the cameras' and the
        rig's go beside it), then the project takes them, undoably; ``resolve`` (default: the check box) solves
        the keys with shot sets again first, in a thread. True when the files were written and the edit started."""
        w = self.window_
        if self.result is None or self.estimating:
            w.inform("Measure the puppet", "There is no estimate to save yet" + (f": {self.error}" if self.error
                                                                                 else "."))
            return False
        bad = self.result.unconstrained
        if bad and not w.confirm("Save and Use anyway?", f"{len(bad)} estimate(s) are not fixed by these poses yet "
                                 f"(for example {bad[0].name}: +-{bad[0].std:.2g} {bad[0].unit}); their values may be "
                                 f"far off. {bad[0].advice}.\n\nSave and use the measurement anyway?"):
            return False
        if path is None:
            path, _ = QFileDialog.getSaveFileName(self, "Save the measured puppet",
                                                  str(default_puppet_path(w, self.template)), "puppet (*.toml)")
            if not path:
                return False
        result, ids = self.result, self.camera_ids
        saved = save_measurement(w, result, ids, path)
        if saved is None:
            return False
        self.saved, puppet = saved
        project = w.document.project
        resolve = self.resolve_box.isChecked() if resolve is None else resolve
        if not resolve or not any(k.shots is not None for k in project.timeline.keys):
            self._use(puppet, result, None)
            return True
        by_id = dict(zip(ids, result.cameras))
        keys = project.timeline.keys  # a snapshot: the thread never reads the timeline being edited
        world = project.world

        def job(progress):
            return resolve_keys(puppet, keys, by_id, world, progress=lambda d, t: progress("re-solving keys",
                                                                                                d, t))
        self._job = JobThread(job)
        self._job.progress.connect(self._on_progress)
        self._job.succeeded.connect(lambda out: self._use(puppet, result, out))
        self._job.failed.connect(lambda text: w.inform("Cannot re-solve the keys", text))
        self._job.finished.connect(self._job_ended)
        self.progress.setVisible(True)
        self._job.start()
        self._refresh()
        return True

    def _job_ended(self):
        self._job.wait()
        self._job = None
        self.progress.setVisible(False)
        self._refresh()

    def _use(self, puppet, result, resolved):
        text = use_measurement(self.window_, puppet, result, self.camera_ids, self.saved, resolved)
        if text is not None:
            self.advice.setText(text)
        return text is not None

    # --- closing -------------------------------------------------------------------------------------------------
    def _stop_work(self):
        self._wait()


def open_measure_puppet(window):
    """Tools > Measure the puppet: show the wizard (the one already open, or a new one); returns it."""
    return show_tool(window, "measure_puppet", lambda: MeasurePuppetDialog(window))


def install_measure_puppet(window, menu):
    """Add Tools > Measure the puppet... to ``menu`` and ``window.actions["measure_puppet"]``."""
    action = QAction("&Measure the puppet...", window)
    action.setToolTip("measure the puppet's bones, its markers and the cameras from a few held poses")
    action.triggered.connect(lambda checked=False: open_measure_puppet(window))
    menu.addAction(action)
    window.actions["measure_puppet"] = action
    return action
