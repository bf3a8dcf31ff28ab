"""The window's tools beyond keying: Tools > Calibrate colours, Calibrate camera and Measure the puppet, Key > Auto
key on hold and Re-solve keys from their shots, File > Load camera calibration and Open sources. :func:`install` adds the actions to a MainWindow
(which calls it once at construction).
"""

from __future__ import annotations

from PyQt6.QtGui import QAction

from .auto_keys import AutoKeys
from .dialogs.calibration_files import load_camera_calibration
from .dialogs.camera_calibration import install_camera_calibration
from .dialogs.colour_calibration import calibrate_colours
from .dialogs.measure_puppet import install_measure_puppet
from .dialogs.sources_dialog import install_sources
from .resolve_keys import install_resolve_keys


def install(window):
    """Add the tools' actions to ``window.actions`` and its menus; ``window.auto_keys`` feeds on its packets."""
    window.auto_keys = AutoKeys(window)
    window.packet_shown.connect(window.auto_keys.feed)

    calib = QAction("Calibrate &colours...", window)
    calib.triggered.connect(lambda checked=False: calibrate_colours(window))
    window.menu("&Tools").addAction(calib)
    window.actions["calibrate_colours"] = calib
    install_camera_calibration(window, window.menu("&Tools"))
    install_measure_puppet(window, window.menu("&Tools"))

    auto = QAction("Auto key on hold", window)
    auto.setCheckable(True)
    auto.setToolTip("insert a key at the playhead each time the puppet holds still")
    auto.toggled.connect(window.auto_keys.set_enabled)
    window.menu("&Key").addAction(auto)
    window.actions["auto_key"] = auto
    install_resolve_keys(window, window.menu("&Key"))

    load = QAction("Load camera &calibration...", window)
    load.triggered.connect(lambda checked=False: load_camera_calibration(window))
    file_menu = window.menu("&File")
    file_menu.insertAction(window.actions["quit"], load)
    window.actions["load_calibration"] = load
    install_sources(window)
