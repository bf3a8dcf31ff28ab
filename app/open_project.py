"""The open document: the Project (a plain puppetcam object), its file, the QUndoStack of its edits, autosave.

Edits go through :meth:`Document.push` (a core timeline command, done and recorded on the undo stack). The
project is dirty when the undo stack is not at its clean index.
"""

from __future__ import annotations

import logging
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from PyQt6.QtCore import QObject, pyqtSignal
from PyQt6.QtGui import QUndoStack

from puppetcam.export.bvh import write_bvh
from puppetcam.export.gltf import write_gltf
from puppetcam.export.tables import write_json
from puppetcam.model import default_puppet
from puppetcam.project import (SUFFIX, Project, discard_autosave, load_project, recover_project,
                               recovery_available, save_project, write_autosave)

from .undo import push

log = logging.getLogger(__name__)

EXPORTERS = {"bvh": write_bvh, "gltf": write_gltf, "json": write_json}
UNTITLED = "untitled" + SUFFIX


class Document(QObject):
    """project : the Project; path : its file (None until saved); undo : QUndoStack.

    autosave_dir : where an untitled project autosaves (as ``untitled.puppetcam.autosave``).
    ``replaced(project)`` when a new or opened project takes the place of the old one; ``dirty_changed(bool)``.
    """

    replaced = pyqtSignal(object)
    dirty_changed = pyqtSignal(bool)
    autosaved = pyqtSignal(object)  # the autosave's path, or the OSError that stopped it (background autosaves)

    def __init__(self, project=None, *, path=None, autosave_dir=None, parent=None):
        super().__init__(parent)
        self.project = project or Project.for_puppet(default_puppet(), name="untitled")
        self.path = None if path is None else Path(path)
        self.autosave_dir = Path(autosave_dir) if autosave_dir is not None else None
        self.undo = QUndoStack(self)
        self.undo.cleanChanged.connect(self._clean_changed)
        self._writer = ThreadPoolExecutor(max_workers=1, thread_name_prefix="autosave")  # one at a time, in order
        self._pending = None

    def _clean_changed(self, clean):
        self.dirty_changed.emit(not clean)

    @property
    def dirty(self):
        return not self.undo.isClean()

    @property
    def title(self):
        return (self.path.name if self.path else "untitled") + (" *" if self.dirty else "")

    def push(self, command):
        """Do a core timeline command and record it (ValueError when it cannot apply)."""
        return push(self.undo, self.project.timeline, command)

    # --- files ---------------------------------------------------------------------------------------------------
    def replace(self, project, path=None):
        self.project = project
        self.path = None if path is None else Path(path)
        self.undo.clear()
        self.undo.setClean()
        self.replaced.emit(project)

    def open(self, path):
        """Load ``path`` (errors name the file) and make it the document."""
        self.replace(load_project(path), path)

    def recover(self, path):
        """Load the autosave of ``path`` (or of the untitled project when None); the document stays dirty."""
        target = self.autosave_target(path)
        project = recover_project(target)
        self.replace(project, path)
        self.undo.resetClean()  # the recovered changes are not in the file yet
        self.dirty_changed.emit(True)

    def save(self, path=None):
        self.wait_for_autosave()  # its file must not come back after the save removes it
        path = Path(path) if path is not None else self.path
        if path is None:
            raise ValueError("the project has no file yet: use Save As")
        if path.suffix != SUFFIX:
            path = path.with_name(path.name + SUFFIX)
        save_project(path, self.project)
        if self.path is None and self.autosave_dir is not None:
            discard_autosave(self.autosave_dir / UNTITLED)
        self.path = path
        self.undo.setClean()
        return path

    def autosave_target(self, path=None):
        """The project path whose autosave is used: the file's, or the untitled one in autosave_dir."""
        if path is not None:
            return Path(path)
        return None if self.autosave_dir is None else self.autosave_dir / UNTITLED

    def recovery_available(self, path=None):
        target = self.autosave_target(path)
        return target is not None and recovery_available(target)

    def _autosave_writer(self, project):
        """A function writing ``project``'s autosave, or None when there are no unsaved changes or no place."""
        target = self.autosave_target(self.path)
        if not self.dirty or target is None:
            return None

        def write():
            target.parent.mkdir(parents=True, exist_ok=True)
            return write_autosave(target, project)
        return write

    def autosave(self):
        """Write the autosave when there are unsaved changes; returns its path or None."""
        write = self._autosave_writer(self.project)
        return None if write is None else write()

    def autosave_in_background(self):
        """Like :meth:`autosave`, written by a thread from a snapshot (a long timeline takes a tenth of a second
        to write, which the GUI thread should not wait for); ``autosaved`` tells how it went. Returns False when
        there was nothing to write or one is still being written."""
        if not self.dirty or (self._pending is not None and not self._pending.done()):
            return False  # (the snapshot is not made for nothing)
        write = self._autosave_writer(self.project.snapshot())
        if write is None:
            return False

        def job():
            try:
                self.autosaved.emit(write())  # queued to the GUI thread
            except OSError as exc:
                self.autosaved.emit(exc)
        self._pending = self._writer.submit(job)
        return True

    def wait_for_autosave(self):
        """Let a background autosave finish (before a save, or when the window closes)."""
        if self._pending is not None:
            self._pending.result()
            self._pending = None

    def export(self, kind, path, *, fps):
        """Write the timeline as ``kind`` ("bvh", "gltf" or "json") to ``path``."""
        if kind not in EXPORTERS:
            raise ValueError(f"export kind must be one of {', '.join(EXPORTERS)}, got {kind!r}")
        if len(self.project.timeline) == 0:
            raise ValueError("the timeline has no keys to export")
        EXPORTERS[kind](path, self.project.timeline, fps=fps)
        return Path(path)
