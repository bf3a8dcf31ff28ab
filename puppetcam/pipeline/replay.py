"""Offline replay: a recorded session (or a set of videos) through the tracker into a keyframe timeline.

Frame-sets stream from the capture layer one at a time; the tracker detects and solves each; a key selector
turns the solved frames into keys. Per frame only a summary row is kept (time, RMS, iterations, failed), so a
long recording costs memory for its keys and a few numbers a frame, nothing more.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..calibration.yaml_io import load_intrinsics
from ..capture import MultiCapture, load_session, open_session, source_from_spec
from ..capture.session import MANIFEST_NAME
from ..markers.detector import MarkerDetector
from ..markers.profile import default_profile
from ..model.camera import default_intrinsics, scale_intrinsics
from ..model.puppet import Puppet
from ..project import CameraEntry, Project, SourceEntry
from ..timeline import Timeline
from .keys import key_selector
from .framefit import FrameFit
from .parallel import Prefetch, check_workers, default_workers, detection_pool
from .review import reviewer
from .tracker import Tracker

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FrameRow:
    """The per-frame summary replay keeps: what the RMS/iterations plot and the summary table need.
    fell_out : ids of the cameras that should have had a frame in this set and had none (a damaged or truncated
    video, a camera lost while recording); notes : the tracker's notes on the set's images."""

    index: int
    time_s: float
    rms_px: float
    iterations: int
    failed: bool
    reason: str
    fell_out: tuple = ()
    notes: tuple = ()


@dataclass(frozen=True)
class ReplayReport:
    """timeline : the keys made; rows : one FrameRow per frame-set; cameras : their Intrinsics; camera_ids : in
    order; paths : what was replayed (a session folder, or one video per camera); is_session : which;
    profiles : per camera the colour profile it was tracked with (None: the puppet's own colours); warnings :
    what the replay had to work around (a calibration made at another image size); calibration_files : per camera
    the intrinsics YAML given for it (absolute), None for the session's own or a guess."""

    timeline: Timeline
    rows: tuple
    cameras: tuple
    camera_ids: tuple
    paths: tuple
    is_session: bool
    profiles: tuple = ()
    warnings: tuple = ()
    calibration_files: tuple = ()

    @property
    def source(self):
        return ", ".join(str(p) for p in self.paths)

    @property
    def frames(self):
        return len(self.rows)

    @property
    def failed_frames(self):
        return sum(r.failed for r in self.rows)

    @property
    def mean_rms_px(self):
        good = [r.rms_px for r in self.rows if not r.failed]
        return float(np.mean(good)) if good else math.nan

    @property
    def fell_out_frames(self):
        """Frame-sets in which some camera should have had a frame and had none."""
        return sum(bool(r.fell_out) for r in self.rows)

    @property
    def fell_out_cameras(self):
        """The ids of the cameras that fell out of some frame-set, sorted."""
        return tuple(sorted({c for r in self.rows for c in r.fell_out}))

    def summary(self):
        """A short table: frames, keys, mean RMS, the failed frames and the sets a camera fell out of."""
        failed = [r for r in self.rows if r.failed]
        lines = [f"{'frames':<14}{self.frames}", f"{'keys':<14}{len(self.timeline)}",
                 f"{'mean RMS px':<14}{self.mean_rms_px:.3f}", f"{'failed frames':<14}{len(failed)}"]
        for r in failed[:5]:
            lines.append(f"  frame {r.index} ({r.time_s:.2f} s): {r.reason}")
        if len(failed) > 5:
            lines.append(f"  ... and {len(failed) - 5} more")
        if self.fell_out_frames:
            cams = ", ".join(self.fell_out_cameras)
            lines.append(f"{'camera fell out':<14}{self.fell_out_frames} frame-sets ({cams}: damaged, truncated or "
                         "lost video; solved from the other cameras, flagged in frames.csv)")
        lines += [f"warning: {w}" for w in self.warnings]
        return "\n".join(lines)

    def to_project(self, *, name: str = "animation", fps: float | None = None) -> Project:
        """The replay as a :class:`~puppetcam.project.Project`: the puppet, the timeline, every camera with the
        intrinsics it was tracked with (and the calibration file given for it), the sources (absolute paths) and
        the colour profiles.

        Parameters
        ----------
        name : str, default "animation"
            The project's name.
        fps : float, optional
            The project's frame rate (default: :data:`puppetcam.project.DEFAULT_FPS`).

        Returns
        -------
        Project
            A new project; :func:`puppetcam.save_project` writes it.

        Examples
        --------
        >>> import puppetcam
        >>> report = puppetcam.replay(puppetcam.data.sample_session("keyframes"), puppetcam.default_puppet())
        >>> project = report.to_project(name="take1")
        >>> [c.camera_id for c in project.cameras], [s.kind for s in project.sources], len(project.timeline)
        (['cam0', 'cam1'], ['session'], 4)
        """
        if self.is_session:
            sources = [SourceEntry("session", str(self.paths[0].resolve()))]
        else:
            sources = [SourceEntry("images" if p.is_dir() else "video", str(p.resolve()), cid)
                       for p, cid in zip(self.paths, self.camera_ids)]
        shared, own = project_profiles(self.camera_ids, self.profiles)
        extra = {} if fps is None else {"fps": fps}
        return Project.for_puppet(
            self.timeline.puppet, name=name, timeline=self.timeline, sources=sources,
            cameras=[CameraEntry(cid, cam, calibration_file=f) for cid, cam, f in
                     zip(self.camera_ids, self.cameras, self.calibration_files or [None] * len(self.cameras))],
            colour_profile=shared, camera_colour_profiles=own, **extra)


def project_profiles(camera_ids, profiles):
    """The project's colour fields for per-camera ``profiles``: (shared profile or None, {camera id: profile})."""
    profiles = dict(zip(camera_ids, profiles))
    if len({id(p) for p in profiles.values()}) <= 1:  # one profile (or none) for every camera
        return next(iter(profiles.values()), None), {}
    return None, {cid: p for cid, p in profiles.items() if p is not None}


PathLike = str | os.PathLike


def _as_paths(paths, *, name="paths", allow_none=False):
    """``paths`` as a list: one ``str``/``os.PathLike`` is one path (never a string's characters), else a
    sequence of them. Entries become :class:`~pathlib.Path` (None stays None where ``allow_none``).
    ValueError names ``name`` and the entry that is not a path."""
    if isinstance(paths, (str, os.PathLike)):
        return [Path(paths)]
    try:
        items = list(paths)
    except TypeError:
        raise ValueError(f"{name} must be a path (str or os.PathLike) or a list of paths, got "
                         f"{type(paths).__name__}") from None
    out = []
    for i, p in enumerate(items):
        if p is None and allow_none:
            out.append(None)
        elif isinstance(p, (str, os.PathLike)):
            out.append(Path(p))
        else:
            raise ValueError(f"{name}[{i}] must be a path (str or os.PathLike), got {type(p).__name__}")
    return out


def open_sources(paths: PathLike | Sequence[PathLike], *,
                 calibrations: PathLike | Sequence[PathLike | None] | None = None):
    """A (not yet open) MultiCapture and each camera's Intrinsics for a session folder or a list of videos.

    paths : one session folder (with session.json) or video, or a list: one video file / image folder per camera
    calibrations : per camera, an intrinsics YAML path or None (default: the session's, else the 60 degree guess);
        one path alone for a single camera
    """
    paths = _as_paths(paths)
    if calibrations is not None:
        calibrations = _as_paths(calibrations, name="calibrations", allow_none=True)
    if not paths:
        raise ValueError("nothing to replay: give a session folder or one video per camera")
    if len(paths) == 1 and (paths[0] / MANIFEST_NAME).is_file():
        session = load_session(paths[0])
        given = list(calibrations or [None] * len(session.cameras))
        if len(given) != len(session.cameras):
            raise ValueError(f"{paths[0]}: {len(given)} calibration(s) for {len(session.cameras)} cameras")
        cams = []
        for cam, calib in zip(session.cameras, given):
            path = calib or cam.calibration
            cams.append(load_intrinsics(path) if path else default_intrinsics(cam.width, cam.height))
        return open_session(paths[0]), cams, session.camera_ids
    sources = [source_from_spec(p, camera_id=f"cam{c}") for c, p in enumerate(paths)]
    multi = MultiCapture(sources)
    given = list(calibrations or [None] * len(paths))
    if len(given) != len(paths):
        raise ValueError(f"{len(given)} calibration(s) for {len(paths)} videos")
    # cameras without a calibration get the default guess once their first frame shows the image size
    cams = [None if c is None else load_intrinsics(c) for c in given]
    return multi, cams, tuple(s.camera_id for s in sources)


def camera_profiles(profile, n_cameras, puppet: Puppet):
    """Per camera the colour profile to track with: ``profile`` is None (the puppet's colours), one
    ColourProfile for every camera, or a sequence of one per camera (None entries: the puppet's). ValueError
    when the count does not match the cameras or a profile is for another puppet."""
    from ..markers.profile import ColourProfile

    if profile is None or isinstance(profile, ColourProfile):
        profiles = [profile] * n_cameras
    else:
        profiles = list(profile)
        if len(profiles) == 1:
            profiles = profiles * n_cameras
        if len(profiles) != n_cameras:
            raise ValueError(f"{len(profiles)} colour profiles for {n_cameras} cameras: give one for all cameras or "
                             "one per camera, in camera order")
    for c, p in enumerate(profiles):
        if p is None:
            continue
        if not isinstance(p, ColourProfile):
            raise ValueError(f"colour profile {c} must be a ColourProfile or None, got {type(p).__name__}")
        try:
            p.check_joints(puppet.marker_names)
        except ValueError as exc:
            raise ValueError(f"the colour profile of camera {c} is not for puppet {puppet.name!r}: {exc}") from None
    return profiles


def replay(paths: PathLike | Sequence[PathLike], puppet: Puppet, *, keys: str = "holds", nth: int = 10,
           profile=None, calibrations: PathLike | Sequence[PathLike | None] | None = None, progress=None,
           on_frame: Callable | None = None, tracker_options: dict | None = None,
           on_key: Callable | None = None, workers: int | None = None) -> ReplayReport:
    """Replay a recording through the tracker and key it.

    Parameters
    ----------
    paths : str or os.PathLike, or a list of them
        A session folder (``session.json`` inside, as ``puppetcam record`` writes) or one video, or a list of
        one video file or image folder per camera. A string is one path, never iterated.
    puppet : Puppet
        The puppet seen (:func:`puppetcam.default_puppet`, or :func:`puppetcam.load_puppet` of its file).
    keys : {"holds", "every", "nth"}, default "holds"
        Which frames become keys: one per held pose, every frame (motion capture) or every ``nth`` frame.
    nth : int, default 10
        With ``keys="nth"``: every this many frames.
    profile : ColourProfile or sequence of ColourProfile, optional
        The marker colours, one for all cameras or one per camera (cameras see hues differently; None entries
        and the default: the puppet's own colours).
    calibrations : str or os.PathLike, or a list of them (None entries allowed), optional
        Per camera an intrinsics YAML (:func:`puppetcam.load_calibration` reads them); default: the session's,
        else a 60 degree field of view guess.
    progress : object with ``update(n)``, optional
        Advanced once per frame-set (a :class:`puppetcam.progress.Progress` bar).
    on_frame : callable, optional
        Called with each :class:`FrameFit`, the frame-set's images and the cameras' Intrinsics (for overlays);
        keep nothing heavy.
    tracker_options : dict, optional
        Keyword options for :class:`Tracker`.
    on_key : callable, optional
        Called with each :class:`~puppetcam.timeline.Keyframe` as soon as it is made (a live stream's key events).
    workers : int, optional
        How many threads work on the take. 1: the calling thread reads, detects and solves, one step after the
        other. N >= 2: the next frame-sets are decoded on a thread of their own (a few ahead, in order) and up
        to N of a frame-set's cameras are detected at once (the calling thread does one of them); the solves
        stay in frame order on the calling thread, since each frame's search goes around the previous frame's
        solve. The result is the same to the last bit whatever ``workers`` is, and ``on_frame``, ``on_key`` and
        ``progress`` are called on the calling thread, in frame order. Every thread has ended when replay
        returns or raises. Default: the cores this process may use, at most one per camera (at least 2 where
        there are two cores), see :func:`puppetcam.pipeline.parallel.default_workers`.

    Returns
    -------
    ReplayReport
        The timeline of keys, one :class:`FrameRow` per frame-set, the cameras; ``report.to_project()`` makes
        the project file's contents.

    Raises
    ------
    ValueError
        A path that is not a path, calibrations or profiles that do not match the cameras, no frames, ``workers``
        not a whole number >= 1.

    Examples
    --------
    >>> import puppetcam
    >>> report = puppetcam.replay(puppetcam.data.sample_session("keyframes"), puppetcam.default_puppet())
    >>> report.frames, len(report.timeline), report.failed_frames
    (90, 4, 0)
    >>> print(report.summary())
    frames        90
    keys          4
    mean RMS px   0...
    failed frames 0
    """
    workers = None if workers is None else check_workers(workers)
    paths = _as_paths(paths)
    multi, cams, camera_ids = open_sources(paths, calibrations=calibrations)
    workers = default_workers(len(camera_ids)) if workers is None else workers
    given = [None] * len(camera_ids) if calibrations is None else \
        _as_paths(calibrations, name="calibrations", allow_none=True)
    calibration_files = tuple(None if c is None else str(c.resolve()) for c in given)
    profiles = camera_profiles(profile, len(camera_ids), puppet)
    detectors = [MarkerDetector(p or default_profile(puppet), puppet.marker_names) for p in profiles]
    # a doubtful fit is keyed with the fit check's note, as the app keys one
    selector = key_selector(keys, puppet, nth=nth, review=reviewer(puppet))
    rows = []
    made = []
    warned = []
    tracker = None
    with ExitStack() as stack:  # closed in reverse: the detection threads, the decoding thread, the videos
        stack.enter_context(multi)
        props = multi.properties()
        cams = _fit_calibrations(cams, camera_ids, props, warned)
        frame_sets = multi if workers == 1 else stack.enter_context(Prefetch(multi))
        pool = detection_pool(workers, len(camera_ids))
        if pool is not None:
            stack.callback(pool.shutdown, cancel_futures=True)
        for frame_set in frame_sets:
            images = [None if f is None else f.image for f in frame_set.frames]
            if tracker is None:
                # a video without calibration gets the default guess for the size it delivers
                cams = [c if c is not None else _guess(cid, props.get(cid), img, warned)
                        for c, cid, img in zip(cams, camera_ids, images)]
                tracker = Tracker(puppet, cams, detectors, executor=pool, **(tracker_options or {}))
            times = [f.timestamp_s for f in frame_set.frames if f is not None]
            # a set where every camera dropped its frame still gets a time, right after the last one
            time_s = float(min(times)) if times else (rows[-1].time_s + 1e-3 if rows else 0.0)
            fit = tracker.step(images, index=frame_set.index, time_s=time_s)
            rows.append(_row(fit, frame_set.fell_out))
            new = selector.feed(fit)
            made += new
            if on_key is not None:
                for key in new:
                    on_key(key)
            if on_frame is not None:
                on_frame(fit, images, tracker.cameras)
            if progress is not None:
                progress.update(1)
    last = selector.finish()
    made += last
    if on_key is not None:
        for key in last:
            on_key(key)
    if tracker is None:
        raise ValueError(f"{paths[0]}: no frames to replay")
    timeline = Timeline(puppet, made)
    paths = tuple(Path(p) for p in paths)
    is_session = len(paths) == 1 and (paths[0] / MANIFEST_NAME).is_file()
    return ReplayReport(timeline, tuple(rows), tuple(cams), tuple(camera_ids), paths, is_session, tuple(profiles),
                        tuple(warned), calibration_files)


def _fit_calibrations(cams, camera_ids, properties, warned):
    """Each camera's intrinsics against the size its video delivers: the same shape at another size is scaled
    to it (with a warning: a webcam recorded at another resolution than it was calibrated at), another shape is
    refused."""
    out = []
    for cam, cid in zip(cams, camera_ids):
        props = properties.get(cid)
        size = None if props is None else props.size
        if cam is None or size is None or size == (cam.width, cam.height):
            out.append(cam)
            continue
        w, h = size
        if abs(w / h - cam.width / cam.height) > 0.01 * cam.width / cam.height:
            raise ValueError(f"{cid}: the video is {w}x{h} but its calibration is for {cam.width}x{cam.height} (another "
                             "shape): give the calibration made at this resolution (--calibration)")
        scaled = scale_intrinsics(cam, w, h)
        msg = (f"{cid}: the video is {w}x{h}, its calibration is for {cam.width}x{cam.height}: scaled to the "
               "video's size; calibrate at this resolution for the best fit")
        log.warning(msg)
        warned.append(msg)
        out.append(scaled)
    return out


def _guess(camera_id, props, image, warned):
    """The uncalibrated guess for a camera, from the size its source reports or its first image."""
    if props is not None and props.size is not None:
        return default_intrinsics(*props.size)
    if image is not None:
        return default_intrinsics(image.shape[1], image.shape[0])
    msg = f"{camera_id}: its video could not be opened and it has no calibration; it sits the replay out"
    log.warning(msg)
    warned.append(msg)
    return default_intrinsics(640, 480)


def _row(fit: FrameFit, fell_out=()):
    r = fit.result
    return FrameRow(fit.index, fit.time_s, math.nan if r is None else float(r.rms_px),
                    0 if r is None else int(r.iterations), bool(fit.failed), fit.reason, tuple(fell_out),
                    tuple(fit.notes))
