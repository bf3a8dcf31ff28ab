"""The project's settings in the window: its frame rate, the marker colours it tracks with, and the key edits
that are not mouse gestures (scale the selection's span by a factor, mark keys reviewed).

Changing a setting is an undoable edit (:class:`app.undo.ProjectSetting`) so it is saved with the project and
an unsaved change is noticed like any other. :func:`install` adds the actions to a MainWindow.
"""

from __future__ import annotations

from pathlib import Path

from PyQt6.QtGui import QAction
from PyQt6.QtWidgets import QInputDialog

from puppetcam.markers import load_profile

from ..undo import set_project
from .file_prompt import open_and_load


def set_fps(window, fps=None):
    """Play > Frame rate: the project's fps (asks when ``fps`` is None). Returns True when it changed."""
    project = window.document.project
    if fps is None:
        fps, ok = QInputDialog.getDouble(window, "Frame rate", "frames per second (playback, snapping, export)",
                                         project.fps, 1.0, 240.0, 3)
        if not ok:
            return False
    if float(fps) == project.fps:
        return False
    try:
        set_project(window.document.undo, project, "fps", float(fps), f"frame rate {float(fps):g} fps")
    except ValueError as exc:
        window.inform("Frame rate", str(exc))
        return False
    window.show_message(f"project frame rate {project.fps:g} fps")
    return True


def use_profile(window, profile, text="use learned colours", *, camera_id=None):
    """Track with ``profile`` from the next frame on: in camera ``camera_id`` alone (colours learned from its
    frame), or with None in every camera (None as ``profile``: the puppet's own colours, which also forgets the
    cameras' own). An undoable project edit, so the colours are saved with the project."""
    project = window.document.project  # the window follows the project's events: the tracker takes the colours
    stack = window.document.undo
    try:
        if camera_id is not None:
            set_project(stack, project, "camera_colour_profiles", {**project.camera_colour_profiles,
                                                                     camera_id: profile}, text)
        elif not project.camera_colour_profiles:
            set_project(stack, project, "colour_profile", profile, text)
        else:  # every camera: the shared profile, and no camera keeps colours of its own
            stack.beginMacro(text)
            try:
                set_project(stack, project, "colour_profile", profile, text)
                set_project(stack, project, "camera_colour_profiles", {}, text)
            finally:
                stack.endMacro()
    except ValueError as exc:
        window.inform("Colour profile", str(exc))
        return False
    return True


def load_colour_profile(window, path=None):
    """Tools > Load colour profile: a `puppetcam colours` file (asks for one when ``path`` is None). A file that
    cannot be read, or names joints the puppet has no marker on, is reported and nothing changes."""
    loaded = open_and_load(window, load_profile, path=path, caption="Load colour profile",
                           file_filter="colour profiles (*.json)", error_title="Cannot load colour profile")
    if loaded is None:
        return False
    path, profile = loaded
    markers = set(window.document.project.puppet.marker_names)
    unknown = sorted({j for c in profile.colours for j in c.joints} - markers)
    if unknown:
        window.inform("Cannot load colour profile", f"{path}:\nit names joints without a marker on this puppet: "
                                                    f"{', '.join(unknown)}")
        return False
    if use_profile(window, profile, f"colours from {Path(path).name}"):
        window.show_message(f"tracking with the colours of {Path(path).name}")
        return True
    return False


def scale_selection(window, percent=None):
    """Edit > Scale selected keys: stretch or squeeze the selection's span (asks for the percentage)."""
    if percent is None:
        percent, ok = QInputDialog.getDouble(window, "Scale selected keys",
                                             "new length of the selection's span, % (keys after it follow)",
                                             100.0, 5.0, 2000.0, 1)
        if not ok:
            return False
    return window.timeline.scale_selected(percent / 100.0)


def install(window):
    def add(menu, name, text, slot, tip=""):
        action = QAction(text, window)
        action.setToolTip(tip)
        action.triggered.connect(lambda checked=False: slot())
        window.menu(menu).addAction(action)
        window.actions[name] = action

    add("&Edit", "scale_keys", "Scale selected keys...", lambda: scale_selection(window),
        "stretch or squeeze the span of the selected keys (Ctrl+drag a key does it with the mouse)")
    add("&Edit", "mark_reviewed", "Mark keys reviewed", lambda: window.timeline.mark_reviewed(),
        "clear the review note (orange flag) of the selected keys")
    add("&Play", "fps", "Frame rate...", lambda: set_fps(window), "the project's frames per second")
    add("&Tools", "load_profile", "Load colour profile...", lambda: load_colour_profile(window))
    add("&Tools", "default_profile", "Use the puppet's own colours",
        lambda: use_profile(window, None, "use the puppet's colours"))
