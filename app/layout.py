"""Keeping the window layout between runs: the docks' places and sizes and the window geometry, in a QSettings.

Camera docks appear when a camera's first frame arrives, after the saved state was restored, so each is put
back in its saved place as it is made (:meth:`LayoutKeeper.restore_dock`). View > Reset layout goes back to the
default arrangement.
"""

from __future__ import annotations

from PyQt6.QtCore import Qt
from PyQt6.QtGui import QAction

LAYOUT_VERSION = 1  # bump when the docks change so an old saved layout is not applied to new panels


class LayoutKeeper:
    """window : the MainWindow; settings : a QSettings, or None to keep nothing."""

    def __init__(self, window, settings):
        self.window = window
        self.settings = settings
        self.restored = False
        reset = QAction("Reset layout", window)
        reset.triggered.connect(lambda checked=False: self.reset())
        window.menu("&View").addAction(reset)
        window.actions["reset_layout"] = reset
        self.restore()

    def restore(self):
        """Apply the saved geometry and dock state; True when there was one."""
        if self.settings is None:
            return False
        geometry = self.settings.value("window/geometry")
        state = self.settings.value("window/state")
        if geometry is not None:
            self.window.restoreGeometry(geometry)
        if state is not None:
            self.restored = bool(self.window.restoreState(state, LAYOUT_VERSION))
        return self.restored

    def restore_dock(self, dock):
        """Put a dock made after :meth:`restore` where the saved layout had it; False when it had none."""
        return self.restored and self.window.restoreDockWidget(dock)

    def save(self):
        if self.settings is None:
            return
        self.settings.setValue("window/geometry", self.window.saveGeometry())
        self.settings.setValue("window/state", self.window.saveState(LAYOUT_VERSION))
        self.settings.sync()

    def reset(self):
        """Every dock back in the window, in the default arrangement."""
        w = self.window
        for dock in (w.view3d_dock, w.status_dock, w.timeline_dock, *w._camera_docks.values()):
            dock.setFloating(False)
            dock.show()
        area = Qt.DockWidgetArea
        w.addDockWidget(area.RightDockWidgetArea, w.view3d_dock)
        w.addDockWidget(area.RightDockWidgetArea, w.status_dock)
        w.addDockWidget(area.BottomDockWidgetArea, w.timeline_dock)
        previous = None
        for dock in w._camera_docks.values():
            w.addDockWidget(area.LeftDockWidgetArea, dock)
            if previous is not None:
                w.splitDockWidget(previous, dock, Qt.Orientation.Horizontal)
            previous = dock
        w.arrange_docks()
