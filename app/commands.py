"""The QUndoStack side of the timeline's command objects: one QUndoCommand adapter for every core command."""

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
