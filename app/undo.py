"""The QUndoStack side of the edits: one QUndoCommand adapter for every core timeline command, and one for the
project's settings (frame rate, colour profile), and one for core commands that edit the whole project (a measured
puppet and cameras taken into use)."""

from __future__ import annotations

from PyQt6.QtGui import QUndoCommand


class TimelineCommand(QUndoCommand):
    """Wraps a :class:`puppetcam.timeline.Command`; redo/undo call its do/undo on the timeline.

    Built by :func:`push`, which does the command first so that a command that cannot apply raises
    ValueError and never reaches the stack.
    """

    def __init__(self, command, timeline):
        super().__init__(command.text)
        self.command = command
        self.timeline = timeline
        self._skip_first_redo = True

    def redo(self):
        if self._skip_first_redo:  # already done by push()
            self._skip_first_redo = False
            return
        self.command.do(self.timeline)

    def undo(self):
        self.command.undo(self.timeline)


def push(stack, timeline, command):
    """Do ``command`` on ``timeline`` and put it on the QUndoStack ``stack``; raises ValueError (and records
    nothing) when it cannot apply."""
    command.do(timeline)
    wrapped = TimelineCommand(command, timeline)
    wrapped.setText(command.text)  # the command may have refined its text while doing
    stack.push(wrapped)
    return wrapped


class ProjectSetting(QUndoCommand):
    """Set one attribute of the project (its frame rate, its colour profile) as an undoable edit.

    The project tells its subscribers (:class:`puppetcam.project.ProjectChange`) after every change, redo and undo,
    so the window follows it (the playback timer, the tracker's colours) without a callback here.
    """

    def __init__(self, project, attribute, value, text):
        super().__init__(text)
        self.project, self.attribute, self.value = project, attribute, value
        self.old = getattr(project, attribute)

    def _set(self, value):
        setattr(self.project, self.attribute, value)  # the project validates and sends the change

    def redo(self):
        self._set(self.value)

    def undo(self):
        self._set(self.old)


def set_project(stack, project, attribute, value, text):
    """Push a :class:`ProjectSetting` (ValueError, and nothing pushed, when the project refuses the value)."""
    command = ProjectSetting(project, attribute, value, text)
    project.check_setting(attribute, value)  # before anything reaches the stack
    stack.push(command)
    return command


class ProjectCommand(QUndoCommand):
    """Wraps a core command that edits the whole project (``do(project)`` / ``undo(project)``: using a measured
    puppet, :class:`puppetcam.project.measurement.UseMeasurement`). Built by :func:`push_project`, which does it
    first, so a command that cannot apply raises ValueError and never reaches the stack."""

    def __init__(self, command, project):
        super().__init__(command.text)
        self.command, self.project = command, project
        self._skip_first_redo = True

    def redo(self):
        if self._skip_first_redo:
            self._skip_first_redo = False
            return
        self.command.do(self.project)

    def undo(self):
        self.command.undo(self.project)


def push_project(stack, project, command):
    """Do ``command`` on ``project`` and put it on ``stack`` (ValueError, and nothing recorded, when it fails)."""
    command.do(project)
    wrapped = ProjectCommand(command, project)
    stack.push(wrapped)
    return wrapped
