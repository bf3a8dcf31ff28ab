"""Ask for a file, load it, report the error: the one way the app's dialogs and menus open a file that the user
picks (colour profile, camera calibration, board description)."""

from __future__ import annotations

from PyQt6.QtWidgets import QFileDialog


def open_and_load(window, load, *, caption, file_filter, error_title, path=None, parent=None, name_file=True,
                  status=None):
    """``(path, load(path))``, or None when the user cancelled or the file could not be read.

    window : the MainWindow (its ``inform`` and ``show_message`` report the error)
    load : reads the file, raising ValueError or OSError when it cannot
    path : the file (None: ask for one, with ``caption`` and ``file_filter``, over ``parent`` or the window)
    name_file : put the file's path before the error (off when the loader's errors already name it)
    status : when given, the status bar also says "<status> not loaded: <error>"
    """
    if path is None:
        path, _ = QFileDialog.getOpenFileName(parent or window, caption, "", file_filter)
        if not path:
            return None
    try:
        return path, load(path)
    except (ValueError, OSError) as exc:
        window.inform(error_title, f"{path}:\n{exc}" if name_file else str(exc))
        if status is not None:
            window.show_message(f"{status} not loaded: {exc}")
        return None
