"""The frame of the window's live tool dialogs (Calibrate camera, Measure the puppet): not modal, fed every packet
the window shows (``window.packet_shown``), closed with the window, their threads ended when they close.

A subclass calls :meth:`LiveToolDialog.follow_window` once its widgets exist, implements ``_on_packet(packet)``,
and ends its work in ``_stop_work`` (called once, on the GUI thread, after it stopped listening).
"""

from __future__ import annotations

from PyQt6.QtCore import QEvent, QTimer
from PyQt6.QtWidgets import QDialog


class LiveToolDialog(QDialog):
    """A non-modal dialog over ``window`` (a MainWindow) that follows its live packets."""

    def __init__(self, window, title):
        super().__init__(window)
        self.setWindowTitle(title)
        self.setModal(False)
        self.window_ = window
        self._closed = False

    def follow_window(self):
        """Start taking the window's packets and closing with it."""
        self.finished.connect(self._shutdown)
        self.window_.packet_shown.connect(self._on_packet)
        self.window_.installEventFilter(self)

    def _on_packet(self, packet):
        raise NotImplementedError

    def _stop_work(self):
        """End the dialog's threads (a subclass's; nothing here)."""

    def eventFilter(self, obj, event):
        if obj is self.window_ and event.type() == QEvent.Type.Close:
            QTimer.singleShot(0, self._window_closed)
        return False

    def closeEvent(self, event):
        super().closeEvent(event)
        if event.isAccepted():
            self._shutdown()

    def _window_closed(self):
        if not self._closed and not self.window_.isVisible():
            self.close()

    def _shutdown(self, *_):
        if self._closed:
            return
        self._closed = True
        self.window_.packet_shown.disconnect(self._on_packet)
        self.window_.removeEventFilter(self)
        self._stop_work()


def show_tool(window, attribute, make):
    """Show the tool dialog kept as ``window.<attribute>``: the one already open, raised, or a new one from
    ``make()``. Returns it."""
    dialog = getattr(window, attribute, None)
    if dialog is not None and not dialog._closed:
        dialog.raise_()
        dialog.activateWindow()
        return dialog
    if dialog is not None:
        dialog.deleteLater()
    dialog = make()
    setattr(window, attribute, dialog)
    dialog.show()
    return dialog
