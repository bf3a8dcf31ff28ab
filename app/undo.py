"""The QUndoStack side of the edits: one QUndoCommand adapter for every core timeline command, and one for the
project's settings (frame rate, colour profile)."""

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

    apply(value) is called after every change (redo and undo) so the window can follow it: restart the
    playback timer, hand the tracker the colours. Nothing happens when the value is already set.
    """

    def __init__(self, project, attribute, value, text, apply=None):
        super().__init__(text)
        self.project, self.attribute, self.value = project, attribute, value
        self.old = getattr(project, attribute)
        self.apply = apply

    def _set(self, value):
        setattr(self.project, self.attribute, value)  # the project validates
        if self.apply is not None:
            self.apply(value)

    def redo(self):
        self._set(self.value)

    def undo(self):
        self._set(self.old)


def set_project(stack, project, attribute, value, text, apply=None):
    """Push a :class:`ProjectSetting` (ValueError, and nothing pushed, when the project refuses the value)."""
    command = ProjectSetting(project, attribute, value, text, apply)
    old = command.old
    setattr(project, attribute, value)  # validate before anything reaches the stack
    setattr(project, attribute, old)
    stack.push(command)
    return command
