"""What the app captures from: a recorded session, video files (one per camera) or live cameras."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from ..calibration.yaml_io import load_intrinsics
from ..capture import DeviceMode, MultiCapture, source_from_spec
from ..capture.session import MANIFEST_NAME, load_session
from ..data import sample_session, sample_sessions
from ..model import Intrinsics
from ..project import SourceEntry
from ..project.document import resolve_source
from .replay import open_sources

DEFAULT_SAMPLE = "keyframes"


@dataclass(frozen=True)
class SourceSpec:
    """paths : one session folder or one video per camera; devices : camera indices or device paths (live);
    calibrations : per camera an intrinsics YAML, an Intrinsics value (a project's own) or None (default: the
    session's or a guess);
    modes : the live cameras' requested DeviceMode, one shared by all or one per device (default: the
    driver's size and rate in MJPG)."""

    paths: tuple = ()
    devices: tuple = ()
    calibrations: tuple = ()
    modes: tuple = ()

    def __post_init__(self):
        if bool(self.paths) == bool(self.devices):
            raise ValueError("give either files (a session folder or videos) or live cameras, not both or neither")
        object.__setattr__(self, "modes", tuple(self.modes))
        if self.modes and not self.devices:
            raise ValueError("modes (size, fps, pixel format) apply to live cameras only, not to files")
        if self.modes and len(self.modes) not in (1, len(self.devices)):
            raise ValueError(f"modes needs one DeviceMode for all cameras or one per camera "
                             f"({len(self.devices)}), got {len(self.modes)}")
        bad = [m for m in self.modes if not isinstance(m, DeviceMode)]
        if bad:
            raise ValueError(f"modes must be DeviceMode values, got {bad[0]!r}")

    def mode(self, c):
        """The DeviceMode requested for live camera ``c`` (the driver's mode when none was given)."""
        if not self.modes:
            return DeviceMode()
        return self.modes[0] if len(self.modes) == 1 else self.modes[c]

    @classmethod
    def sample(cls, name=DEFAULT_SAMPLE):
        """A bundled sample recording (:func:`puppetcam.data.sample_session`).

        ValueError naming the bundled recordings for a name that is not one (the shot folder ``"shots"`` is no
        recording: ``puppetcam shots`` keys it); FileNotFoundError when the samples are not installed."""
        recordings = sample_sessions("recording")
        if name not in recordings:
            shots = f" ({name!r} is a shot folder: key it with 'puppetcam shots {name}')" \
                if name in sample_sessions("shots") else ""
            raise ValueError(f"unknown sample recording {name!r}; the bundled ones are {', '.join(recordings)}"
                             f"{shots}")
        return cls(paths=(str(sample_session(name)),))

    @property
    def is_session(self):
        return len(self.paths) == 1 and (Path(self.paths[0]) / MANIFEST_NAME).is_file()

    def open(self):
        """(MultiCapture not yet open, Intrinsics or None per camera, camera ids): the worker's opener."""
        if self.paths:
            files = [c if isinstance(c, (str, Path)) else None for c in self.calibrations]
            multi, cams, ids = open_sources(self.paths, calibrations=files or None)
            given = [c if isinstance(c, Intrinsics) else None for c in self.calibrations]
            return multi, [g or c for g, c in zip(given, cams)] if given else cams, ids
        sources = [source_from_spec(d, camera_id=f"cam{c}", **self.mode(c).options())
                   for c, d in enumerate(self.devices)]
        multi = MultiCapture(sources, allow_missing=True)
        given = list(self.calibrations) or [None] * len(sources)
        cams = [c if c is None or isinstance(c, Intrinsics) else load_intrinsics(c) for c in given]
        return multi, cams, tuple(s.camera_id for s in sources)

    def entries(self):
        """The project's SourceEntry values for these sources: the session or videos, or the live cameras with
        the mode each was asked for."""
        if self.devices:
            return tuple(SourceEntry("device", str(d), f"cam{c}", self.mode(c) if self.modes else None)
                         for c, d in enumerate(self.devices))
        if self.is_session:
            return (SourceEntry("session", str(Path(self.paths[0]).resolve())),)
        return tuple(SourceEntry("video", str(Path(p).resolve()), f"cam{c}") for c, p in enumerate(self.paths))

    @classmethod
    def from_entries(cls, entries, project_file=None):
        """The spec of a project's sources: its live cameras, or its recordings (None when they are gone). A
        recording's relative path is relative to the folder of ``project_file``, the file the entries were read
        from (:func:`puppetcam.project.document.resolve_source`), never to the current directory."""
        entries = [resolve_source(e, project_file) for e in entries]
        devices = [e for e in entries if e.kind == "device"]
        if devices:
            modes = tuple(e.mode or DeviceMode() for e in devices)
            return cls(devices=tuple(int(e.path) if e.path.isdigit() else e.path for e in devices),
                       modes=modes if any(e.mode is not None for e in devices) else ())
        paths = tuple(e.path for e in entries if e.kind in ("session", "video"))
        if not paths or not all(Path(p).exists() for p in paths):
            return None
        return cls(paths=paths[:1] if entries[0].kind == "session" else paths)

    @classmethod
    def from_project(cls, project, project_file=None):
        """The spec that captures from the sources of ``project`` (read from ``project_file``, the folder relative
        source paths are relative to) again with the project's own camera intrinsics (what its keys were made
        with, even where the calibration files are gone), or None when its recordings are gone. Live cameras get
        only calibrated intrinsics, and not when asked for another size (a guess is made again from their first
        frame, and a camera may come up at another size than it was calibrated at)."""
        spec = cls.from_entries(project.sources, project_file)
        if spec is None or not project.cameras:
            return spec
        if spec.is_session:
            ids = load_session(spec.paths[0]).camera_ids
        else:
            ids = tuple(f"cam{c}" for c in range(len(spec.paths or spec.devices)))
        by_id = {c.camera_id: c.intrinsics for c in project.cameras}
        if not set(ids) <= set(by_id):
            return spec
        cams = [by_id[i] for i in ids]
        if spec.devices:
            cams = [k if k.calibrated and spec.mode(c).size in (None, (k.width, k.height)) else None
                    for c, k in enumerate(cams)]
            if not any(cams):
                return spec
        return replace(spec, calibrations=tuple(cams))

    def camera_files(self):
        """Per camera the file its frames are read from (a video, an image sequence), absolute, or None for a live
        camera: where a shot's frame can be read again (:class:`puppetcam.shots.FrameSource`)."""
        if self.devices:
            return (None,) * len(self.devices)
        if self.is_session:
            folder = Path(self.paths[0]).resolve()
            return tuple(str(folder / c.video) for c in load_session(folder).cameras)
        return tuple(str(Path(p).resolve()) for p in self.paths)

    def describe(self):
        text = ", ".join(str(p) for p in (self.paths or self.devices))
        modes = sorted({str(m) for m in self.modes})
        return f"{text} ({'; '.join(modes)})" if modes else text
