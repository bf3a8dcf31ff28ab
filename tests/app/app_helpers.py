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


def make_window(qtbot, tmp_path, *, spec=None, opener=None, yes=True, start=True, pace=False, isolate=False):
    answers = Answers(yes)
    doc = Document(autosave_dir=tmp_path / "autosave")
    window = MainWindow(doc, confirm=answers.confirm, inform=answers.inform, pace=pace, isolate=isolate)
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
