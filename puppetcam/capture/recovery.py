"""What makes a recording survive a killed recorder: per-camera timestamp files written as frames reach the
video, a lock that tells a running recorder from a dead one, and :func:`recover_session`, which rebuilds a
session from the videos and timestamp files a recorder left behind.

**Timestamp file** ``<camera>.timestamps.tsv``, append-only, one line per frame handed to the camera's video
encoder, flushed to the operating system at once (so a SIGKILL loses none of it)::

    # puppetcam.timestamps 1
    0	0.000000
    1	0.016702
    3	0.050110

The first column is the set (lockstep read) the frame belongs to, the second its time in seconds from the
session start; the k-th line belongs to frame k of the video. The recorder deletes these files once it has
written the complete manifest.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
from pathlib import Path

import numpy as np

from ..fileio import atomic_write_text
from .manifest import (MANIFEST_NAME, MAX_TIME_S, Session, SessionCamera, dumps_manifest, parse_manifest,
                       read_manifest)
from .avi import count_avi_frames
from .source import CaptureError
from .video import VideoFileSource

try:
    import fcntl
except ImportError:  # not POSIX: no lock, a recording in progress cannot be told from a dead one
    fcntl = None

logger = logging.getLogger(__name__)

TIMESTAMPS_HEADER = "# puppetcam.timestamps 1"
MAX_SET_GAP = 1_000_000  # sets between two frames of a camera (4.6 h away at 60 fps); more is a damaged line
TIMESTAMPS_SUFFIX = ".timestamps.tsv"
LOCK_NAME = ".recording.lock"


def timestamps_name(camera_id):
    return f"{camera_id}{TIMESTAMPS_SUFFIX}"


class TimestampLog:
    """The append-only timestamp file of one camera (written by its encoder thread)."""

    def __init__(self, path):
        self.path = Path(path)
        self._fh = open(self.path, "w", encoding="ascii", newline="\n")  # noqa: SIM115 - closed by close()
        self._fh.write(TIMESTAMPS_HEADER + "\n")
        self._fh.flush()

    def append(self, set_index, timestamp_s):
        # one write and one flush a frame: the line reaches the OS before the next frame is encoded
        self._fh.write(f"{int(set_index)}\t{float(timestamp_s):.6f}\n")
        self._fh.flush()

    def close(self):
        if not self._fh.closed:
            self._fh.close()


def read_timestamps(path):
    """(sets, times) from a timestamp file: ndarray int (N,), ndarray float (N,). Reading stops, with a warning,
    at the first line that is torn (the recorder was killed while writing it) or breaks the rules (sets strictly
    increasing from 0 by at most MAX_SET_GAP, times finite and not decreasing): what comes before it is kept."""
    path = Path(path)
    sets, times = [], []
    with open(path, "rb") as fh:
        data = fh.read()
    lines = data.split(b"\n")
    torn = lines.pop()  # text after the last newline: a line the kill cut short (or b"")
    if not lines or lines[0].rstrip(b"\r").decode("ascii", "replace") != TIMESTAMPS_HEADER:
        logger.warning("%s: not a puppetcam timestamp file (first line); ignored", path)
        return np.zeros(0, np.int64), np.zeros(0)
    last_set, last_t = -1, -math.inf
    for number, raw in enumerate(lines[1:], start=2):
        problem = None
        try:
            a, b = raw.decode("ascii").split("\t")
            s, t = int(a), float(b)
        except (ValueError, UnicodeDecodeError):
            problem = "not 'set<TAB>seconds'"
        else:
            if s <= last_set or s - last_set > MAX_SET_GAP or not math.isfinite(t) or abs(t) > MAX_TIME_S \
                    or t < last_t:
                problem = "set or time out of order"
        if problem is not None:
            logger.warning("%s: line %d: %s; keeping the %d frames before it", path, number, problem, len(sets))
            break
        sets.append(s)
        times.append(t)
        last_set, last_t = s, t
    if torn:
        logger.info("%s: its last line was cut short (the recorder was killed while writing it)", path)
    return np.asarray(sets, dtype=np.int64), np.asarray(times, dtype=float)


# -- the recorder's lock --------------------------------------------------------------------------------------------
class RecordingLock:
    """Held by a recorder while it writes into a session folder; the operating system releases it when the
    process dies, however it dies."""

    def __init__(self, folder):
        self.path = Path(folder) / LOCK_NAME
        self._fd = None

    def acquire(self):
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                raise CaptureError(self.path.parent, "another recorder is writing into this folder") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd
        return self

    def release(self):
        if self._fd is None:
            return
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()
        os.close(self._fd)
        self._fd = None


def recording_in_progress(folder):
    """True when a live recorder holds the folder's lock."""
    path = Path(folder) / LOCK_NAME
    if fcntl is None or not path.exists():
        return False
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)  # closing drops the probe's lock
    return False


# -- recovery --------------------------------------------------------------------------------------------------------
def count_frames(path):
    """The number of frames of the video at ``path`` that reached the disk whole: for an AVI file its complete
    frame chunks (no decoding: a frame cut off by the kill does not count), else, or when the file is damaged,
    one past the index of its last decodable frame; 0 when it does not open."""
    try:
        chunks = count_avi_frames(path)
    except OSError as exc:
        logger.warning("%s: cannot be read: %s", path, exc)
        return 0
    if chunks is not None:
        return chunks
    try:
        with VideoFileSource(path, camera_id="count") as src:
            last = -1
            for frame in src:
                last = frame.index
            return last + 1
    except CaptureError as exc:
        logger.warning("%s", exc)
        return 0


def timestamps_files(folder, doc):
    """Per camera id, its timestamp file in ``folder`` if there is one."""
    out = {}
    for cam in doc.get("cameras", []):
        name = cam.get("timestamps_file") or timestamps_name(cam["id"])
        path = Path(folder) / name
        if path.is_file():
            out[cam["id"]] = path
    return out


def needs_recovery(session, folder, doc):
    """A session whose recorder neither finished nor was recovered, and left timestamp files."""
    return not session.complete and not session.recovered and bool(timestamps_files(folder, doc))


def recover_session(folder, *, save=True):
    """Rebuild a session whose recorder was killed from what reached the disk: each camera's video (the frames
    that reached it whole are counted, see :func:`count_frames`) and timestamp file (the set and time of each
    frame). Frame k of a video gets
    the k-th timestamp; frames the video lost (still in the encoder's buffers at the kill) are dropped, so are
    timestamps without a frame. The rebuilt session says ``recovered``; with ``save`` (and when the folder can
    be written) its manifest is saved, marked recovered, so the next load is immediate.

    A session that is complete, already recovered, still being recorded, or that has no timestamp files
    (written by an older puppetcam) is returned as its manifest says.
    """
    folder = Path(folder)
    path = folder / MANIFEST_NAME
    if not path.is_file():
        raise CaptureError(folder, f"is not a session folder (no {MANIFEST_NAME})")
    doc = read_manifest(path)
    session = parse_manifest(path, doc)
    if session.complete or session.recovered:
        return session
    if recording_in_progress(folder):
        logger.info("%s: still being recorded; reading the manifest as last saved", folder)
        return session
    files = timestamps_files(folder, doc)
    if not files:
        logger.warning("%s: the recording did not finish cleanly and left no timestamp files; replaying what the "
                       "manifest lists", folder)
        return session
    per_camera = {}
    for cam in session.cameras:
        listed = cam.timestamps_s
        m_sets = np.flatnonzero(np.isfinite(listed))
        sets, times = (read_timestamps(files[cam.camera_id]) if cam.camera_id in files
                       else (np.zeros(0, np.int64), np.zeros(0)))
        if len(m_sets) > len(sets):  # the manifest's last save knew more than the file (a damaged file)
            sets, times = m_sets, listed[m_sets]
        on_disk = count_frames(cam.video)
        n = min(on_disk, len(sets))
        per_camera[cam.camera_id] = (sets[:n], times[:n], on_disk, len(sets))
    n_sets = max((int(s[-1]) + 1 for s, *_ in per_camera.values() if len(s)), default=0)
    cameras = []
    for cam in session.cameras:
        sets, times, on_disk, listed = per_camera[cam.camera_id]
        stamps = np.full(n_sets, math.nan)
        stamps[sets] = times
        cameras.append(SessionCamera(cam.camera_id, cam.video, cam.width, cam.height, cam.fps, cam.source,
                                     cam.calibration, stamps, cam.state, cam.reason))
        logger.info("%s: %d frames in the video, %d timestamps; %d kept", cam.camera_id, on_disk, listed, len(sets))
    rebuilt = Session(folder, session.fps, session.codec, False, session.created_utc, tuple(cameras), recovered=True)
    logger.warning("%s: the recording did not finish cleanly; rebuilt %d sets from the videos and timestamp files "
                   "(%s)", folder, n_sets, ", ".join(f"{c.camera_id} {c.frames} frames" for c in cameras))
    if save:
        _save(path, doc, rebuilt)
    return rebuilt


def _save(path, doc, session):
    doc = dict(doc)
    doc["recovered"] = True
    doc["complete"] = False
    doc["sets"] = session.sets
    cams = []
    for raw, cam in zip(doc["cameras"], session.cameras):
        raw = dict(raw)
        raw["timestamps_s"] = [None if not math.isfinite(t) else float(t) for t in cam.timestamps_s]
        raw["frames"] = cam.frames
        cams.append(raw)
    doc["cameras"] = cams
    try:
        atomic_write_text(path, dumps_manifest(doc))
    except OSError as exc:
        logger.warning("%s: cannot save the recovered manifest (%s); it will be rebuilt at every load", path, exc)
