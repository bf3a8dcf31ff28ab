"""The interface every frame source implements, and the error a source raises.

A source is opened, read frame by frame, and closed::

    with VideoFileSource("take1.avi", camera_id="cam0") as src:
        print(src.properties.fps)
        for frame in src:
            ...

:meth:`FrameSource.read` returns the next :class:`~puppetcam.capture.frames.Frame`, or ``None`` when a finite
source has no more frames. Anything that goes wrong with the source as a whole (cannot open, device unplugged)
raises :class:`CaptureError` naming the device or file and why. A damaged *frame* of a file (undecodable, or of
another size than the file's) is skipped instead: the source logs it, lists it in :attr:`FrameSource.skipped`,
and delivers the next good frame with its own index, so the gap shows in the indices.
"""

from __future__ import annotations

import abc
import logging

logger = logging.getLogger(__name__)

SKIPPED_KEPT = 100  # damaged frames listed per open (all are counted)
SKIPPED_LOGGED = 10  # damaged frames logged as warnings per open


class CaptureError(OSError):
    """A camera, video or image sequence cannot be opened or read.

    ``source`` is the device or file as the user named it, ``reason`` says why. ``str(error)`` is one line,
    ``"<source>: <reason>"``, which the command line prints as is.
    """

    def __init__(self, source, reason):
        self.source = str(source)
        self.reason = str(reason)
        super().__init__(f"{self.source}: {self.reason}")

    def __reduce__(self):  # keep the two-argument constructor picklable
        return (type(self), (self.source, self.reason))


class Stream:
    """The reading protocol shared by a frame source and a multi-camera capture: a context manager that opens
    and closes, and an iterator that opens if needed and reads until ``read()`` returns None. Subclasses provide
    ``is_open``, ``open()``, ``read()`` and ``close()``."""

    def __enter__(self):
        return self.open()

    def __exit__(self, exc_type, exc, tb):
        self.close()
        return False

    def __iter__(self):
        if not self.is_open:
            self.open()
        while True:
            item = self.read()
            if item is None:
                return
            yield item


class FrameSource(Stream, abc.ABC):
    """Base class of frame sources: open/read/properties/close, a context manager and an iterator.

    Subclasses implement :meth:`_open` (returning :class:`SourceProperties`), :meth:`_read` and :meth:`_close`,
    and :meth:`_seek` if they can seek. Opening an open source, or closing a closed one, does nothing.
    A closed source can be opened again (this is how a lost camera is retried); it then starts at frame 0.
    File sources are finite by construction: indices only grow between seeks, and no read loops forever.
    """

    #: True for a live camera (not seekable, frames arrive in real time); read before the source is opened
    live = False

    def __init__(self, *, camera_id):
        if not isinstance(camera_id, str) or not camera_id:
            raise ValueError(f"camera_id must be a non-empty string, got {camera_id!r}")
        self.camera_id = camera_id
        self._properties = None
        self._skipped = []
        self._skipped_count = 0
        self.end_reason = ""

    @property
    def skipped(self):
        """(index, reason) of the damaged frames skipped since the source was opened (the first
        ``SKIPPED_KEPT``; :attr:`skipped_count` counts them all)."""
        return tuple(self._skipped)

    @property
    def skipped_count(self):
        return self._skipped_count

    # -- public interface -------------------------------------------------------------------------------
    @property
    @abc.abstractmethod
    def name(self):
        """The device or file this source reads, for messages."""

    @property
    def is_open(self):
        return self._properties is not None

    @property
    def properties(self):
        """:class:`SourceProperties` of the open source."""
        if self._properties is None:
            raise CaptureError(self.name, "source is not open (call open() or use it in a 'with' block)")
        return self._properties

    def open(self):
        """Open the source; raises :class:`CaptureError` if it cannot. Returns ``self``."""
        if self._properties is None:
            self._skipped, self._skipped_count, self.end_reason = [], 0, ""
            self._properties = self._open()
            logger.debug("opened %s as %s: %s", self.name, self.camera_id, self._properties)
        return self

    def read(self):
        """The next :class:`Frame`, or ``None`` at the end of a finite source."""
        if self._properties is None:
            raise CaptureError(self.name, "read() on a source that is not open")
        return self._read()

    def seek(self, index):
        """Position the source so that the next :meth:`read` returns frame ``index`` (exactly)."""
        props = self.properties
        index = int(index)
        if index < 0:
            raise ValueError(f"index must be >= 0, got {index}")
        if not props.seekable:
            raise CaptureError(self.name, f"cannot seek: a {props.kind} source is not seekable")
        self._seek(index)

    def close(self):
        if self._properties is not None:
            self._properties = None
            self._close()
            logger.debug("closed %s", self.name)

    def __repr__(self):
        state = "open" if self.is_open else "closed"
        return f"<{type(self).__name__} {self.camera_id} {self.name!r} {state}>"

    # -- for subclasses -----------------------------------------------------------------------------------
    @abc.abstractmethod
    def _open(self):
        """Open the underlying device or file and return its :class:`SourceProperties`."""

    @abc.abstractmethod
    def _read(self):
        """Return the next Frame or None at the end."""

    @abc.abstractmethod
    def _close(self):
        """Release the underlying device or file."""

    def _seek(self, index):
        raise CaptureError(self.name, "cannot seek")

    def _skip_frame(self, index, reason):
        """Record a damaged frame that is skipped (logged as a warning for the first few)."""
        self._skipped_count += 1
        if len(self._skipped) < SKIPPED_KEPT:
            self._skipped.append((int(index), str(reason)))
        level = logging.WARNING if self._skipped_count <= SKIPPED_LOGGED else logging.DEBUG
        logger.log(level, "%s: skipping frame %d: %s", self.name, index, reason)
        if self._skipped_count == SKIPPED_LOGGED:
            logger.warning("%s: more damaged frames are skipped without a warning each", self.name)

    def _ended_early(self, reason):
        """Record why a file ended before the frame count its header gives (logged once)."""
        if not self.end_reason:
            self.end_reason = str(reason)
            logger.warning("%s: %s", self.name, reason)
