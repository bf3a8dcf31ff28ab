"""Change events for the plain-Python documents (the timeline, the project, a view state): observers subscribe a
callback and are called with a frozen change value after every change. No Qt: the app's widgets subscribe and
redraw, the core never knows who listens."""

from __future__ import annotations


class Observable:
    """A mixin: :meth:`subscribe` a callback, :meth:`_emit` a change to every subscriber in order.

    Subclasses call ``Observable.__init__(self)`` (or set ``self._observers = []``) before their first emit."""

    def __init__(self):
        self._observers = []

    def subscribe(self, callback):
        """Call ``callback(change)`` after every change; returns a function that unsubscribes it."""
        self._observers.append(callback)

        def unsubscribe():
            if callback in self._observers:
                self._observers.remove(callback)
        return unsubscribe

    def _emit(self, change):
        for callback in list(self._observers):  # a callback may unsubscribe itself
            callback(change)
        return change
