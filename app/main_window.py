"""The main window: camera views, 3D view, timeline and status panel in docks; menus, toolbar and shortcuts.

The window owns the capture worker (capture, detection, solving run there) and the open :class:`Document`.
Widgets bound to the project (timeline, 3D view, status panel) are rebuilt when the document is replaced.
"""

from __future__ import annotations

import contextlib
import logging
import math
import time
from pathlib import Path

import numpy as np
from PyQt6.QtCore import Qt, QTimer, pyqtSignal
from PyQt6.QtGui import QAction, QKeySequence
from PyQt6.QtWidgets import (QApplication, QDockWidget, QDoubleSpinBox, QFileDialog, QLabel, QMainWindow, QMessageBox,
                             QWidget)

from puppetcam.model import default_puppet
from puppetcam.project import SUFFIX, CameraEntry, Project
from puppetcam.project.document import resolve_source
from puppetcam.timeline import INTERPOLATIONS

from .widgets.camera_view import CameraView
from puppetcam.pipeline.fit_keys import capture_command, key_from_fit
from puppetcam.solve.flips import limbs as puppet_limbs
from puppetcam.pipeline.review import BAD, WARN, assess
from puppetcam.pipeline.sources import SourceSpec
from .dialogs.sources_dialog import start_sources
from .widgets.status_panel import StatusPanel
from . import layout, tools
from .dialogs import project_settings
from .limb_flips import LimbFlips
from .widgets.limb_picker import LimbPicker
from .shot_mode import ShotMode
from .view_state import ViewState
from .widgets.timeline_widget import TimelineWidget
from .widgets.view3d import View3D
from .threads.capture_worker import CaptureWorker

log = logging.getLogger(__name__)


def current_cameras(project, packet, spec):
    """The project's cameras as the capture has them now: the live intrinsics, the calibration file each came from
    (when the source was given one), and the rig pose the project already had for that camera."""
    before = {c.camera_id: c for c in project.cameras}
    files = list(spec.calibrations) if spec is not None else []
    out = []
    for c, (cid, cam) in enumerate(zip(packet.camera_ids, packet.cameras)):
        old = before.get(cid)
        R, t = (old.R_cam_from_rig, old.t_cam_from_rig) if old is not None else (None, None)
        path = files[c] if c < len(files) and isinstance(files[c], str) else None
        if path is None and old is not None and _same_intrinsics(old.intrinsics, cam):
            path = old.calibration_file
        out.append(CameraEntry(cid, cam, R, t, None if path is None else str(Path(path).resolve())))
    return tuple(out)


@contextlib.contextmanager
def busy_cursor():
    """The wait cursor while a save or an export runs on the GUI thread (a tenth of a second for a 900-key
    timeline)."""
    QApplication.setOverrideCursor(Qt.CursorShape.WaitCursor)
    try:
        yield
    finally:
        QApplication.restoreOverrideCursor()


def _same_intrinsics(a, b):
    return ((a.width, a.height) == (b.width, b.height) and np.array_equal(a.K, b.K)
            and np.array_equal(a.dist, b.dist))


def _ask(parent, title, text):
    answer = QMessageBox.question(parent, title, text)
    return answer == QMessageBox.StandardButton.Yes


def _tell(parent, title, text):
    QMessageBox.warning(parent, title, text)


class MainWindow(QMainWindow):
    """document : the Document; confirm(title, text) -> bool and inform(title, text) are the questions and
    warnings shown to the user (message boxes by default; tests answer them). fps : the frame rate of the
    document's project when given (a project keeps its own); pace : play files at their real rate; isolate :
    solve in a separate process; settings : a QSettings where the window layout is kept (None: not kept).
    ``packet_shown(Packet)`` per frame shown."""

    packet_shown = pyqtSignal(object)

    def __init__(self, document, *, confirm=None, inform=None, fps=None, autosave_ms=30000, pace=True,
                 isolate=True, settings=None, stream=None):
        super().__init__()
        self.document = document
        self.stream = stream  # a started puppetcam.stream.Publisher (--stream), or None; closed with the window
        self.confirm = confirm or (lambda title, text: _ask(self, title, text))
        self.inform = inform or (lambda title, text: _tell(self, title, text))
        self.resolve_job = None  # Key > Re-solve keys from their shots, while it runs (app/resolve_keys.py)
        if fps is not None:
            document.project.fps = fps
        self.pace = pace
        self.isolate = isolate
        self.worker = None
        self._unstopped = []  # workers that would not stop: a QThread dropped while it runs takes the app down
        self.spec = None
        self.packet = None
        self._text_shown_at = 0.0
        self.messages = []  # everything shown in the status bar, for the record
        self.camera_views = {}
        self._camera_docks = {}
        self.shot_mode = ShotMode(self)
        self.flips = LimbFlips(self)
        self.setDockNestingEnabled(True)
        self.resize(1400, 900)
        self._make_docks()
        self._make_actions()
        tools.install(self)
        project_settings.install(self)
        self.layout_keeper = layout.LayoutKeeper(self, settings)
        self._bind(document.project)
        document.replaced.connect(self._bind)
        document.dirty_changed.connect(self._update_title)
        self.autosave_timer = QTimer(self)
        self.autosave_timer.setInterval(int(autosave_ms))
        self.autosave_timer.timeout.connect(self.document.autosave_in_background)
        document.autosaved.connect(self._autosaved)
        self.autosave_timer.start()
        self.fps_label = QLabel("")
        self.statusBar().addPermanentWidget(self.fps_label)
        self._update_title()

    @property
    def fps(self):
        """The project's frame rate (playback, snapping, export)."""
        return self.document.project.fps

    @property
    def profile(self):
        """The marker colours the capture tracks with (the project's; None: the puppet's own colours)."""
        return self.document.project.colour_profile

    @profile.setter
    def profile(self, value):
        self.document.project.colour_profile = value

    # --- layout --------------------------------------------------------------------------------------------------
    def _dock(self, title, widget, area):
        dock = QDockWidget(title, self)
        dock.setObjectName(title)
        dock.setWidget(widget)
        self.addDockWidget(area, dock)
        return dock

    def _make_docks(self):
        self.view3d_dock = self._dock("3D view", QWidget(), Qt.DockWidgetArea.RightDockWidgetArea)
        self.status_dock = self._dock("Status", QWidget(), Qt.DockWidgetArea.RightDockWidgetArea)
        self.timeline_dock = self._dock("Timeline", QWidget(), Qt.DockWidgetArea.BottomDockWidgetArea)
        self.limb_picker = LimbPicker()  # every limb's depth choices: one click sets one (app/limb_flips.py)
        self.limb_picker.picked.connect(lambda k, code: self.flips.pick(k, code))
        self.limbs_dock = self._dock("Limbs", self.limb_picker, Qt.DockWidgetArea.RightDockWidgetArea)
        self.resizeDocks([self.timeline_dock], [140], Qt.Orientation.Vertical)

    def _bind(self, project):
        """(Re)build the widgets that show the project, and follow its settings (their edits and undos)."""
        if getattr(self, "_unsubscribe_project", None) is not None:
            self._unsubscribe_project()
        self._unsubscribe_project = project.subscribe(self._on_project_change)
        if self.stream is not None:  # streamed frames are placed in the project's world, as its keys are
            self.stream.world = project.world
        for dock in (self.view3d_dock, self.timeline_dock):
            if hasattr(dock.widget(), "detach"):  # stop the old widgets listening to the old timeline
                dock.widget().detach()
        self.view3d = View3D(project)
        self.view_state = ViewState()  # a new project is looked at from its start
        self.status_panel = StatusPanel(project.puppet, state=self.view_state)
        self.timeline = TimelineWidget(project.timeline, self.document.push, fps=project.fps, state=self.view_state)
        self.view3d_dock.setWidget(self.view3d)
        self.view3d.limb_clicked.connect(self.flip_limb)
        self.flips.reset()
        self.status_dock.setWidget(self.status_panel)
        self.timeline_dock.setWidget(self.timeline)
        self.view_state.subscribe(self._on_view_change)
        self.shot_mode.bind(self.view_state, self.status_panel.shots)
        self.timeline.message.connect(self.show_message)
        self.view3d.set_time(self.timeline.playhead)
        if self.worker is not None:  # the opened project's colours take over from the next frame
            self.worker.set_profiles(project.colour_profile, project.camera_colour_profiles)
        self._update_title()

    def _on_view_change(self, change):
        """The view state changed (the timeline, a shortcut or a script moved the playhead, picked a pose or set the
        limbs): the 3D view and the limb flips follow."""
        if change.attribute == "playhead":
            self.view3d.set_time(change.new)
        else:
            self.flips.on_view_change(change)

    def _on_project_change(self, change):
        """A project setting changed (an edit, its undo or redo): the widgets and the tracker follow it."""
        if change.attribute == "world" and self.stream is not None:
            self.stream.world = change.new
        if change.attribute == "fps":
            self.timeline.set_fps(change.new)
        elif change.attribute == "puppet":  # a measured puppet taken into use, or that undone
            self._bind(self.document.project)
            if self.worker is not None and self.spec is not None:
                self.start_capture(self.spec)  # the tracker solves with the project's puppet
        elif change.attribute in ("colour_profile", "camera_colour_profiles") and self.worker is not None:
            project = self.document.project  # from the next frame on
            self.worker.set_profiles(project.colour_profile, project.camera_colour_profiles)

    def _camera_view(self, camera_id):
        view = self.camera_views.get(camera_id)
        if view is None:
            view = self.camera_views[camera_id] = CameraView(camera_id)
            dock = self._dock(f"Camera {camera_id}", view, Qt.DockWidgetArea.LeftDockWidgetArea)
            if self._camera_docks:
                self.splitDockWidget(list(self._camera_docks.values())[-1], dock, Qt.Orientation.Horizontal)
            self._camera_docks[camera_id] = dock
            if not self.layout_keeper.restore_dock(dock):
                QTimer.singleShot(0, self.arrange_docks)
        return view

    def arrange_docks(self):
        """Cameras side by side taking two thirds of the width; the 3D view over the status panel beside them."""
        cams = list(self._camera_docks.values())
        w, h = self.width(), self.height()
        if cams:
            self.resizeDocks(cams + [self.view3d_dock], [int(0.66 * w / len(cams))] * len(cams) + [int(0.34 * w)],
                             Qt.Orientation.Horizontal)
        self.resizeDocks([self.view3d_dock, self.status_dock], [int(0.4 * h), int(0.35 * h)],
                         Qt.Orientation.Vertical)

    def _make_actions(self):
        bar = self.addToolBar("Main")
        bar.setObjectName("main toolbar")
        menus = self._menus = {name: self.menuBar().addMenu(name) for name in ("&File", "&Edit", "&Key", "&Play",
                                                                               "&View")}

        def act(menu, text, slot, shortcut=None, toolbar=False):
            a = QAction(text, self)
            if shortcut:
                a.setShortcut(QKeySequence(shortcut))
            a.triggered.connect(lambda checked=False: slot())
            menus[menu].addAction(a)
            if toolbar:
                bar.addAction(a)
            return a

        self.actions = {}
        A = self.actions
        A["new"] = act("&File", "&New", self.new_project, QKeySequence.StandardKey.New)
        A["open"] = act("&File", "&Open...", self.open_project, QKeySequence.StandardKey.Open, True)
        A["save"] = act("&File", "&Save", self.save, QKeySequence.StandardKey.Save, True)
        A["save_as"] = act("&File", "Save &As...", self.save_as, QKeySequence.StandardKey.SaveAs)
        menus["&File"].addSeparator()
        for kind, label in (("bvh", "BVH"), ("gltf", "glTF (.glb)"), ("json", "JSON")):
            A[f"export_{kind}"] = act("&File", f"Export {label}...", lambda k=kind: self.export(k))
        menus["&File"].addSeparator()
        A["quit"] = act("&File", "&Quit", self.close, QKeySequence.StandardKey.Quit)
        undo = self.document.undo.createUndoAction(self, "&Undo")
        undo.setShortcut(QKeySequence.StandardKey.Undo)
        redo = self.document.undo.createRedoAction(self, "&Redo")
        redo.setShortcut(QKeySequence.StandardKey.Redo)
        menus["&Edit"].addActions([undo, redo])
        bar.addActions([undo, redo])
        A["undo"], A["redo"] = undo, redo
        A["delete"] = act("&Edit", "&Delete keys", lambda: self.timeline.delete_selected())
        for mode in INTERPOLATIONS:
            A[f"interp_{mode}"] = act("&Edit", f"Interpolation: {mode}",
                                      lambda m=mode: self.timeline.set_interpolation(m))
        bar.addSeparator()
        A["capture"] = act("&Key", "&Capture key", self.capture_key, "Space", True)
        A["add_shot"] = act("&Key", "Add &shot (a held pose from another side)", self.add_shot, "Shift+Space", True)
        A["clear_shots"] = act("&Key", "Clear shots", self.clear_shots, "Esc")
        A["replace"] = act("&Key", "&Replace key", self.replace_key, "R", True)
        A["resolve"] = act("&Key", "Re-solve cold (new hypotheses)", self.resolve_cold)
        bar.addWidget(QLabel(" advance "))
        self.step_box = QDoubleSpinBox()
        self.step_box.setRange(0.0, 60.0)
        self.step_box.setSingleStep(0.1)
        self.step_box.setSuffix(" s")
        self.step_box.setValue(0.5)
        self.step_box.setToolTip("after a capture the playhead advances by this much")
        bar.addWidget(self.step_box)
        bar.addSeparator()
        A["play"] = act("&Play", "&Play/Pause", self.toggle_play, "P", True)
        A["prev"] = act("&Play", "Pre&vious key", lambda: self.timeline.jump_key(-1), "Left", True)
        A["next"] = act("&Play", "&Next key", lambda: self.timeline.jump_key(+1), "Right", True)
        A["pause_cameras"] = act("&Play", "Pause/resume cameras", self.toggle_cameras, "C")
        A["frame3d"] = act("&View", "Frame the figure in 3D", lambda: self.view3d.frame(), "F")
        menus["&Key"].addSeparator()
        for k, limb in enumerate(puppet_limbs(self.document.project.puppet)[:4]):
            # Ctrl: bare digits belong to the focused widget (the alternatives' 1-8, the 3D view's own 1-4)
            A[f"flip_{k + 1}"] = act("&Key", f"Flip the {limb.name} (depth)", lambda k=k: self.flip_limb(k),
                                     f"Ctrl+{k + 1}")

    def menu(self, title):
        """The menu called ``title`` (e.g. "&Tools"), added to the menu bar the first time it is asked for."""
        if title not in self._menus:
            self._menus[title] = self.menuBar().addMenu(title)
        return self._menus[title]

    # --- messages ------------------------------------------------------------------------------------------------
    def show_message(self, text, timeout_ms=8000):
        self.messages.append(text)
        self.statusBar().showMessage(text, timeout_ms)

    def _update_title(self, *_):
        self.setWindowTitle(f"{self.document.title} - puppetcam")

    # --- capture -------------------------------------------------------------------------------------------------
    def start_capture(self, spec=None, *, opener=None):
        """Capture from a SourceSpec (or any opener for the worker); stops the current capture first."""
        self.stop_capture()
        self.spec = spec
        self.worker = CaptureWorker(opener or spec.open, self.document.project.puppet, pace=self.pace,
                                    isolate=self.isolate, profile=self.profile,
                                    camera_profiles=self.document.project.camera_colour_profiles,
                                    publisher=self.stream)
        self.worker.frame_ready.connect(self._on_frame)
        self.worker.status_changed.connect(self._on_status)
        self.worker.error.connect(self._on_error)
        self.worker.ended.connect(lambda: self.show_message("the sources have ended"))
        self.worker.start()
        if spec is not None:
            self.show_message(f"capturing from {spec.describe()}")

    def stop_capture(self):
        self.flips.reset()  # a new worker counts its adoptions from zero
        if self.worker is not None:
            self.worker.frame_ready.disconnect()
            if not self.worker.stop():  # (the worker logged what would not stop)
                self._unstopped.append(self.worker)
                self.show_message("the capture did not stop in time: it ends in the background")
            self.worker = None

    def toggle_cameras(self):
        if self.worker is not None:
            self.worker.set_paused(not self.worker.paused)

    def resolve_cold(self):
        if self.worker is not None:
            self.worker.reset_tracker()

    def _on_frame(self):
        if self.worker is None:
            return
        packet = self.worker.take_latest()
        if packet is None:
            return
        self.packet = packet
        sizes = []
        for c, cid in enumerate(packet.camera_ids):
            view = self._camera_view(cid)
            frame = packet.images[c] if c < len(packet.images) else None
            source = None if frame is None else (frame.shape[1], frame.shape[0])
            view.set_picture(packet.pictures[c], packet.status[c], packet.skew_s, source_size=source,
                             captured_s=packet.captured_s)
            sizes.append(None if source is None else view.display_size(source))
        self.worker.set_display_sizes(sizes)  # the next pictures come at the views' sizes
        self.flips.on_frame(packet)
        self.view3d.set_live(self.live_fit)
        self.shot_mode.on_frame(packet)  # in shot mode: the joint fit of the shots and this frame instead
        self.packet_shown.emit(packet)
        now = time.monotonic()
        if now - self._text_shown_at >= 0.2:  # text panels at 5 Hz: relaying out labels costs the GUI thread
            self._text_shown_at = now
            self.status_panel.show_packet(self.shot_mode.panel_packet(packet), fps=self.worker.fps)
            self.shot_mode.show_text()
            if math.isfinite(self.worker.fps):
                self.fps_label.setText(f"cameras {self.worker.fps:.1f} fps")

    def _on_status(self, status):
        for s in status:
            if s.state in ("disconnected", "lost"):
                self.show_message(f"camera {s.camera_id} {s.state}: {s.reason}")
        self.status_panel.show_status(status)

    def _on_error(self, text):
        self.show_message(f"capture stopped: {text}", 0)
        self.inform("Capture error", f"The capture stopped with an error:\n{text}\n\nThe project is unaffected.")

    @property
    def hypothesis(self):
        """The one-camera alternative pose picked in the status panel (what Capture keys)."""
        return self.view_state.hypothesis

    @property
    def live_fit(self):
        """The live FrameFit as shown and keyed (a flipped one until the tracker follows it: app/limb_flips.py)."""
        return self.flips.live_fit

    def flip_limb(self, k, back=False):
        """Cycle limb ``k``'s depth in the live pose, the other limbs kept (see app/limb_flips.py)."""
        return self.flips.flip(k, back=back)

    def _key_for(self, time_s, verb):
        """A Keyframe from the live fit, or None (after telling the user why) when it is not good enough."""
        fit = self.live_fit
        verdict = assess(fit, self.document.project.puppet)
        if verdict.level == BAD:
            self.inform(f"Cannot {verb} key", f"The fit cannot be keyed:\n{verdict.text}")
            self.show_message(f"no key: {verdict.text}")
            return None
        if verdict.level == WARN and not self.confirm(f"{verb.capitalize()} key anyway?",
                                                      f"The fit has problems:\n{verdict.text}\n\n"
                                                      f"{verb.capitalize()} the key anyway?"):
            self.show_message("key not captured")
            return None
        return key_from_fit(fit, time_s, self.document.project.world, self.packet.camera_ids,
                            hypothesis=self.hypothesis, verdict=verdict, limbs=self.view_state.limbs,
                            puppet=self.document.project.puppet, cameras=self.packet.cameras)

    def capture_key(self):
        """Key the live fit at the playhead, then advance the playhead; while shots are taken, key the shots."""
        if self.view_state.shots is not None:
            return self.shot_mode.key()
        t = self.timeline.playhead
        key = self._key_for(t, "capture")
        if key is None:
            return False
        self.key_at_playhead(key)
        self.show_message(f"key at {t:.2f} s (RMS {key.rms_px:.2f} px)")
        return True

    def add_shot(self):
        """Add the live frame-set as shots of a held pose (see app/shot_mode.py); False when refused."""
        return self.shot_mode.add()

    def clear_shots(self):
        """Drop the shots taken without keying them."""
        return self.shot_mode.clear()

    def key_at_playhead(self, key):
        """Insert ``key`` (made at the playhead) as an undoable edit, select it and advance the playhead by the
        "advance" step: what Capture key and auto key do with a key."""
        self.document.push(capture_command(self.document.project.timeline, key))
        if self.stream is not None:  # a listener (the Blender add-on) keys it too
            self.stream.publish_key(key)
        self.timeline.select([key.time_s])
        self.timeline.set_playhead(self.timeline.snap(key.time_s + self.step_box.value()))

    def replace_key(self):
        """Re-capture the selected key (one) from the live fit."""
        idx = self.timeline.selected_indices()
        if len(idx) != 1:
            self.inform("Replace key", "Select exactly one key to replace.")
            return False
        old = self.document.project.timeline[idx[0]]
        key = self._key_for(old.time_s, "replace")
        if key is None:
            return False
        self.document.push(capture_command(self.document.project.timeline, key))
        if self.stream is not None:
            self.stream.publish_key(key)
        self.show_message(f"replaced the key at {old.time_s:.2f} s")
        return True

    def toggle_play(self):
        self.timeline.set_playing(not self.timeline.playing)

    # --- document ------------------------------------------------------------------------------------------------
    def _may_discard(self):
        return not self.document.dirty or self.confirm("Unsaved changes", "Discard the unsaved changes?")

    def new_project(self):
        if not self._may_discard():
            return False
        cams = ()
        if self.packet is not None:
            cams = tuple(CameraEntry(cid, cam) for cid, cam in zip(self.packet.camera_ids, self.packet.cameras))
        sources = self.spec.entries() if self.spec is not None else ()
        self.document.replace(Project.for_puppet(default_puppet(), name="untitled", cameras=cams, sources=sources))
        return True

    def open_project(self, path=None, *, recover=None):
        """Open a project file (asks for one when ``path`` is None); offers its autosave when it is newer."""
        if not self._may_discard():
            return False
        if path is None:
            path, _ = QFileDialog.getOpenFileName(self, "Open project", "", f"puppetcam projects (*{SUFFIX})")
            if not path:
                return False
        try:
            if recover is None and self.document.recovery_available(path):
                recover = self.confirm("Recover", f"{Path(path).name} has a newer autosave (the app may have "
                                                  f"crashed). Recover the autosaved changes?")
            if recover:
                self.document.recover(path)
            else:
                self.document.open(path)
        except (ValueError, OSError) as exc:
            self.inform("Cannot open", str(exc))
            return False
        spec = SourceSpec.from_project(self.document.project, path)  # relative sources: from the file's folder
        if spec is not None:
            start_sources(self, spec)  # live cameras that do not open are reported by name
        self.show_message(f"opened {path}")
        missing = [resolve_source(e, path).path for e in self.document.project.sources
                   if e.kind in ("session", "video")] if spec is None else []
        if missing:
            self.show_message(f"the project's recordings are not there: {', '.join(missing)}")
        return True

    def save(self):
        if self.document.path is None:
            return self.save_as()
        return self._save(self.document.path)

    def save_as(self, path=None):
        if path is None:
            path, _ = QFileDialog.getSaveFileName(self, "Save project", "", f"puppetcam projects (*{SUFFIX})")
            if not path:
                return False
        return self._save(path)

    def _save(self, path):
        project = self.document.project
        if self.packet is not None:
            project.cameras = current_cameras(project, self.packet, self.spec)
        if self.spec is not None:  # what the project captures from when it is opened again
            project.sources = self.spec.entries()
        try:
            with busy_cursor():
                saved = self.document.save(path)
        except (ValueError, OSError) as exc:
            self.inform("Cannot save", str(exc))
            return False
        self._update_title()
        self.show_message(f"saved {saved}")
        return True

    def autosave(self):
        try:
            target = self.document.autosave()
        except OSError as exc:
            self._autosaved(exc)
            return None
        if target is not None:
            self._autosaved(target)
        return target

    def _autosaved(self, outcome):
        if isinstance(outcome, Exception):
            self.show_message(f"autosave failed: {outcome}")
        else:
            self.show_message(f"autosaved {Path(outcome).name}", 3000)

    def export(self, kind, path=None):
        if path is None:
            ext = {"bvh": "bvh", "gltf": "glb", "json": "json"}[kind]
            path, _ = QFileDialog.getSaveFileName(self, f"Export {kind}", "", f"*.{ext}")
            if not path:
                return False
        try:
            with busy_cursor():
                self.document.export(kind, path, fps=self.fps)
        except (ValueError, OSError) as exc:
            self.inform("Cannot export", str(exc))
            return False
        self.show_message(f"exported {path}")
        return True

    def closeEvent(self, event):
        if not self._may_discard():
            event.ignore()
            return
        self.autosave_timer.stop()
        if self.resolve_job is not None:  # a few keys' re-solve: let it end rather than leave its thread running
            self.resolve_job.wait()
        self.document.wait_for_autosave()
        self.layout_keeper.save()
        self.stop_capture()
        self.timeline.set_playing(False)
        if self.stream is not None:
            self.stream.close()
        event.accept()
