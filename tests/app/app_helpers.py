"""Helpers for the app tests: a main window on a sample session, with answered questions."""

from __future__ import annotations

from PyQt6.QtCore import QPoint, QPointF, Qt
from PyQt6.QtGui import QMouseEvent, QWheelEvent
from PyQt6.QtWidgets import QApplication

from app.open_project import Document
from app.main_window import MainWindow
from puppetcam.pipeline.sources import SourceSpec


class Answers:
    """Stands in for the message boxes: records every question and warning, answers questions with ``yes``."""

    def __init__(self, yes=True):
        self.yes = yes
        self.questions = []
        self.warnings = []

    def confirm(self, title, text):
        self.questions.append((title, text))
        return self.yes

    def inform(self, title, text):
        self.warnings.append((title, text))


def make_window(qtbot, tmp_path, *, spec=None, opener=None, yes=True, start=True, pace=False, isolate=False,
                stream=None):
    answers = Answers(yes)
    doc = Document(autosave_dir=tmp_path / "autosave")
    window = MainWindow(doc, confirm=answers.confirm, inform=answers.inform, pace=pace, isolate=isolate,
                        stream=stream)
    qtbot.addWidget(window, before_close_func=lambda w: w.stop_capture())
    window.show()
    if start:
        window.start_capture(spec or (None if opener else SourceSpec.sample()), opener=opener)
    window.answers = answers
    return window


def wait_for_fit(qtbot, window, timeout=15000):
    """Wait until a frame with a usable fit has been shown."""
    def good():
        p = window.packet
        assert p is not None and not p.fit.failed
    qtbot.waitUntil(good, timeout=timeout)
    return window.packet


def mouse(widget, kind, x, y, *, button=Qt.MouseButton.LeftButton, modifiers=Qt.KeyboardModifier.NoModifier):
    """Send a mouse press / move / release straight to ``widget`` (kind: "press", "move", "release")."""
    types = {"press": QMouseEvent.Type.MouseButtonPress, "move": QMouseEvent.Type.MouseMove,
             "release": QMouseEvent.Type.MouseButtonRelease}
    pos = QPointF(x, y)
    buttons = Qt.MouseButton.NoButton if kind == "release" else button
    ev = QMouseEvent(types[kind], pos, widget.mapToGlobal(pos), button if kind != "move" else Qt.MouseButton.NoButton,
                     buttons, modifiers)
    QApplication.sendEvent(widget, ev)


def wheel(widget, x, y, steps=1):
    pos = QPointF(x, y)
    ev = QWheelEvent(pos, widget.mapToGlobal(pos), QPoint(0, 0), QPoint(0, 120 * steps), Qt.MouseButton.NoButton,
                     Qt.KeyboardModifier.NoModifier, Qt.ScrollPhase.NoScrollPhase, False)
    QApplication.sendEvent(widget, ev)


def one_camera_packet(seed=3):
    """(puppet, problem, Packet) of one camera seeing a seeded random pose of the mannequin, solved: a live
    one-camera fit with depth choices, for the limb flip and picker tests."""
    import math

    import numpy as np

    from app.threads.capture_worker import Packet
    from puppetcam.capture import CameraStatus
    from puppetcam.model import default_puppet
    from puppetcam.pipeline import FrameFit
    from puppetcam.solve import solve
    from puppetcam.synth.problems import make_problem

    puppet = default_puppet()
    pr = make_problem(puppet, np.random.default_rng(seed), n_cameras=1, noise_px=0.5)
    result = solve(puppet, pr.points_px, pr.cameras)
    fit = FrameFit(7, 0.25, pr.points_px, result, False)
    status = (CameraStatus("cam0", "ok", "", 1, 0, 0, 0),)
    return puppet, pr, Packet(7, 0.25, (None,), fit, status, math.nan, tuple(pr.cameras), ("cam0",), 0)


def show_packet(window, packet):
    """``packet`` as the window's live frame, without a worker: the 3D view and the limbs follow it."""
    window.packet = packet
    window.view3d.set_live(window.live_fit)
    window.flips.sync()
