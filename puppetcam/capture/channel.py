"""One camera inside a MultiCapture: its source, its state, and the jobs its capture thread serves.

Split from :mod:`puppetcam.capture.multi` so that the per-camera bookkeeping (faults, retries, positioning a
file at the right frame) stays apart from the orchestration. :meth:`Channel.serve` runs on the camera's
capture thread (or inline); everything else runs on the caller's thread. The two meet only through a
:class:`Job`, whose event orders the worker's writes before the caller's reads.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass

from .source import CaptureError

logger = logging.getLogger(__name__)

END = "end"  # the source has no more frames
NOFRAME = "noframe"  # this camera has no frame for the set (before its offset starts, or a gap in a session)
DAMAGED = "damaged"  # the set's frame is not in the file (skipped as damaged, or lost): the camera fell out
OPENED = "opened"
TIMEOUT = "timeout"
_CATCH_UP_READS = 64  # reads a file source gets to reach a frame after it was positioned short of it


@dataclass(frozen=True)
class Fault:
    reason: str


class Job:
    """A request to one camera: optionally (re)open, then deliver the frame for set ``set_index``."""

    def __init__(self, set_index, *, reopen=False, open_only=False):
        self.set_index = set_index
        self.reopen = reopen
        self.open_only = open_only
        self.result = None
        self._done = threading.Event()

    def finish(self, result):
        self.result = result
        self._done.set()

    @property
    def done(self):
        return self._done.is_set()

    def wait(self, deadline):
        """The job's result, or TIMEOUT if it is not done by ``deadline`` (a time.monotonic() value)."""
        if self._done.wait(max(0.0, deadline - time.monotonic())):
            return self.result
        return TIMEOUT


class Channel:
    """Per-camera state of a MultiCapture (see CameraStatus for the meaning of the counters)."""

    def __init__(self, source):
        self.source = source
        self.camera_id = source.camera_id
        self.live = bool(source.live)
        self.state = "ok"
        self.reason = ""
        self.frames = 0
        self.missing = 0
        self.damaged = 0
        self.dropped = 0
        self.reconnects = 0
        self.failed_retries = 0
        self.retry_at = 0.0
        self.properties = None  # SourceProperties from the last successful open
        self.inflight = None  # the job the capture thread is working on, if any
        self.offset_s = 0.0
        self.set_fps = 30.0
        self.index_map = None
        self.timeout_s = 2.0
        self.retry_interval_s = 0.0
        self.max_retries = None
        self.max_reconnects = None
        self.ended_early = False  # a file that ended before its frame count: the sets after it miss a frame
        self._next_index = 0  # worker side: index of the frame the source's next read returns
        self._last = None  # worker side: the last frame delivered (files: the forward-only position)
        self._ahead = None  # worker side: a frame read for a set whose own frame was missing, kept for its set
        self._last_stamp = None

    def configure(self, *, offset_s, set_fps, index_map, timeout_s, retry_interval_s, max_retries,
                  max_reconnects=None):
        if not math.isfinite(offset_s):
            raise ValueError(f"{self.camera_id}: offset must be finite, got {offset_s}")
        if offset_s != 0.0 and (self.live or index_map is not None):
            raise ValueError(f"{self.camera_id}: a time offset applies to files only")
        self.offset_s = offset_s
        self.set_fps = set_fps
        self.index_map = index_map
        self.timeout_s = timeout_s
        self.retry_interval_s = retry_interval_s
        self.max_retries = max_retries
        self.max_reconnects = max_reconnects

    # -- which frame belongs to a set -------------------------------------------------------------------------
    def target(self, set_index):
        """Frame index of this camera for ``set_index``, None when it has none (live cameras: always None)."""
        if self.live:
            return None
        if self.index_map is not None:
            return self.index_map(set_index)
        props = self.properties
        fps = props.fps if props is not None and math.isfinite(props.fps) else self.set_fps
        # the frame nearest to the set's time in this camera's own timeline (ties go to the later frame)
        index = math.floor((set_index / self.set_fps + self.offset_s) * fps + 0.5 + 1e-9)
        return index if index >= 0 else None

    def frame_count(self):
        """How many frames this camera's file has (its container's count, a session's listed frames), None
        when unknown or live."""
        props = self.properties
        return None if self.live or props is None else props.frame_count

    def expects_frame(self, set_index):
        """Whether this camera should have a frame in set ``set_index`` (so not having one is a miss)."""
        if self.state == "ended":
            return self.ended_early and self._listed(set_index)
        if self.live:
            return True
        target = self.target(set_index)  # a session camera's map says which sets have its frames
        count = self.frame_count()  # None for a file that never opened: its length is unknown
        return target is not None and (count is None or target < count)

    def _listed(self, set_index):
        target = self.target(set_index)
        count = self.frame_count()
        return target is not None and count is not None and target < count

    # -- caller side ------------------------------------------------------------------------------------------
    def job_for(self, set_index, now):
        """The job to submit for ``set_index``, or None (ended, lost, still stalled, waiting to retry, or no
        frame expected)."""
        if self.state in ("ended", "lost"):
            return None
        if self.inflight is not None:
            if not self.inflight.done:  # the capture thread is still blocked in an earlier read
                if self.state == "disconnected" and now >= self.retry_at:
                    self._fault(self.reason, now, True)  # counts as a failed reopen
                return None
            logger.debug("%s: discarding the late result of set %d", self.camera_id, self.inflight.set_index)
            self.inflight = None
        if self.state == "disconnected":
            if now < self.retry_at:
                return None
            job = Job(set_index, reopen=True)
        else:
            if self.properties is not None and not self.live and self.target(set_index) is None:
                return None
            job = Job(set_index)
        self.inflight = job
        return job

    def accept(self, job, result, now):
        """Book the result of ``job``; return the Frame to put in the set, or None."""
        if result is TIMEOUT:
            self.missing += 1
            self._fault(f"no frame within {self.timeout_s:g} s (stalled)", now, job.reopen)
            return None  # self.inflight stays: the thread is still busy with it
        self.inflight = None
        if isinstance(result, Fault):
            self.missing += 1
            self._fault(result.reason, now, job.reopen)
            return None
        if job.reopen:
            self._reconnected()
        if result is END:
            self._ended(job.set_index)
            return None
        if result is DAMAGED:
            self.missing += 1
            self.damaged += 1
            return None
        if result is NOFRAME or result is OPENED:
            return None
        frame = result
        self.frames += 1
        if self.live and self.properties is not None and math.isfinite(self.properties.fps):
            if self._last_stamp is not None:
                gap_frames = (frame.timestamp_s - self._last_stamp) * self.properties.fps
                if gap_frames > 1.5:
                    self.dropped += int(round(gap_frames)) - 1
            self._last_stamp = frame.timestamp_s
        return frame

    def _ended(self, set_index):
        # the worker's writes (self._last, the source's end_reason) are ordered before this by the job's event
        count = self.frame_count()
        read = 0 if self._last is None else self._last.index + 1
        self.state = "ended"
        if count is not None and read < count and self._listed(set_index):
            self.ended_early = True
            self.missing += 1
            why = getattr(self.source, "end_reason", "") or "truncated or damaged file"
            self.reason = f"ended after frame {read} of {count} ({why})"
            logger.warning("%s: %s", self.camera_id, self.reason)
        else:
            self.reason = f"end of file after {self.frames} frames"
            logger.info("%s: %s", self.camera_id, self.reason)

    def _reconnected(self):
        if self.state != "ok":
            self.reconnects += 1
            logger.warning("%s: reconnected (%s) after: %s", self.camera_id, self.source.name, self.reason)
        self.state, self.reason = "ok", ""
        self.failed_retries = 0
        self._last_stamp = None

    def _fault(self, reason, now, was_retry):
        max_retries = self.max_retries
        if was_retry:
            self.failed_retries += 1
        if self.state == "ok":
            logger.warning("%s: disconnected (%s): %s", self.camera_id, self.source.name, reason)
        else:
            logger.debug("%s: retry failed: %s", self.camera_id, reason)
        if max_retries is not None and self.failed_retries >= max_retries and (was_retry or max_retries == 0):
            self.state = "lost"
            self.reason = f"{reason} (gave up after {self.failed_retries} failed reopens)"
            logger.warning("%s: lost: %s", self.camera_id, self.reason)
        elif self.max_reconnects is not None and self.reconnects >= self.max_reconnects:
            self.state = "lost"
            self.reason = f"{reason} (gave up: the fault came back after {self.reconnects} reconnects)"
            logger.warning("%s: lost: %s", self.camera_id, self.reason)
        else:
            self.state = "disconnected"
            self.reason = reason
            # a camera whose thread is still blocked is not retried sooner than a read timeout from now
            stalled = self.inflight is not None and not self.inflight.done
            self.retry_at = now + (max(self.retry_interval_s, self.timeout_s) if stalled else self.retry_interval_s)

    def disconnect_at_open(self, reason, now):
        self.state, self.reason, self.retry_at = "disconnected", reason, now

    # -- capture-thread side ------------------------------------------------------------------------------------
    def serve(self, job):
        """Carry out ``job`` on the source: (re)open if asked, position a file, read one frame."""
        source = self.source
        try:
            if job.reopen:
                source.close()
                source.open()
                self.properties = source.properties
                self._next_index = 0
                self._ahead = None
                if job.open_only:
                    return OPENED
            if self.live:
                frame = source.read()
                return END if frame is None else self._checked(frame)
            return self._file_frame(job.set_index)
        except CaptureError as exc:
            return Fault(exc.reason)
        except Exception as exc:  # noqa: BLE001 - a driver or library bug in one camera must not stop the others
            logger.debug("%s: unexpected error while reading", self.camera_id, exc_info=True)
            return Fault(f"unexpected {type(exc).__name__}: {exc}")

    def _checked(self, frame):
        """The frame, or a Fault when it is empty or of another size than the source's (a misbehaving driver or
        wrapper: reopening is the remedy)."""
        props = self.properties
        if frame.empty:
            return Fault("delivered an empty frame")
        if props is not None and (frame.width, frame.height) != props.size:
            return Fault(f"delivered a {frame.width}x{frame.height} frame, expected {props.width}x{props.height}")
        return frame

    def _file_frame(self, set_index):
        """The frame of a file for set ``set_index``. The position only moves forward, over reopens too: a frame
        index at or before the last one delivered is never read again (the last frame itself is given again
        when a slower camera's frame spans several sets), and a frame the file does not hold gives DAMAGED."""
        target = self.target(set_index)
        if target is None:
            return NOFRAME
        count = self.frame_count()
        if count is not None and target >= count:
            return END
        last = self._last
        if last is not None and target <= last.index:
            return last if target == last.index else DAMAGED
        ahead = self._ahead
        if ahead is not None:
            if ahead.index > target:
                return DAMAGED
            self._ahead = None
            if ahead.index == target:
                return self._deliver(ahead)
        if target != self._next_index:
            self.source.seek(target)
            self._next_index = target
        for _ in range(_CATCH_UP_READS):
            frame = self.source.read()
            if frame is None:
                return END
            checked = self._checked(frame)
            if isinstance(checked, Fault):
                return checked
            self._next_index = frame.index + 1
            if frame.index >= target:
                break
        else:
            return Fault(f"cannot reach frame {target}: the source keeps delivering earlier frames")
        if frame.index > target:
            self._ahead = frame
            return DAMAGED
        return self._deliver(frame)

    def _deliver(self, frame):
        self._last = frame
        return frame

    def close_source(self):
        try:
            self.source.close()
        except (CaptureError, OSError) as exc:
            logger.warning("%s: error while closing %s: %s", self.camera_id, self.source.name, exc)
