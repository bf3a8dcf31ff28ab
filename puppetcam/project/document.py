"""The project document: the puppet, the cameras and their calibration, the sources, and the timeline.

A :class:`Project` is a plain Python object, evented like its timeline (:class:`puppetcam.timeline.Timeline`,
the same :class:`puppetcam.events.Observable`): setting its frame rate, colour profiles, cameras, sources or
world frame sends a :class:`ProjectChange` to its subscribers, so whoever shows the project follows every edit,
undo included. Cameras, sources and the world frame are frozen values. The file format is in
:mod:`puppetcam.project.fileformat` and docs/project-format.md.
"""

from __future__ import annotations

import copy
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..capture.device import DeviceMode
from ..events import Observable
from ..markers import ColourProfile
from ..model.camera import Intrinsics
from ..model.puppet import Puppet, load_puppet, puppet_from_dict, same_puppet
from ..model.puppet_writer import puppet_to_dict
from ..model.views import checked_transform
from ..timeline import R_WORLD_FROM_CAMERA_DEFAULT, Timeline

SOURCE_KINDS = ("session", "video", "images", "device")
DEFAULT_FPS = 30.0
MAX_FPS = 1000.0


def check_fps(fps):
    """``fps`` as a float, or ValueError: a project frame rate is a finite number in (0, 1000]."""
    if isinstance(fps, bool) or not isinstance(fps, (int, float, np.floating)) or not 0 < fps <= MAX_FPS:
        raise ValueError(f"fps must be a number in (0, {MAX_FPS:g}], got {fps!r}")
    return float(fps)


@dataclass(frozen=True)
class CameraEntry:
    """One camera of the project: its id, intrinsics, and (in a calibrated rig) its pose in the rig frame.

    R_cam_from_rig : (3, 3) or None; t_cam_from_rig : (3,) metres or None (both or neither).
    calibration_file : the intrinsics YAML the intrinsics were read from, or None (a guess, or the session's);
    the intrinsics themselves are kept in the project, so it opens even where that file is gone.
    """

    camera_id: str
    intrinsics: Intrinsics
    R_cam_from_rig: np.ndarray | None = None
    t_cam_from_rig: np.ndarray | None = None
    calibration_file: str | None = None

    def __post_init__(self):
        if not isinstance(self.camera_id, str) or not self.camera_id:
            raise ValueError(f"camera_id must be a non-empty string, got {self.camera_id!r}")
        if not isinstance(self.intrinsics, Intrinsics):
            raise ValueError(f"{self.camera_id}: intrinsics must be an Intrinsics")
        if self.calibration_file is not None and (not isinstance(self.calibration_file, str)
                                                  or not self.calibration_file):
            raise ValueError(f"{self.camera_id}: calibration_file must be a non-empty string or None")
        if (self.R_cam_from_rig is None) != (self.t_cam_from_rig is None):
            raise ValueError(f"{self.camera_id}: give both R_cam_from_rig and t_cam_from_rig, or neither")
        if self.R_cam_from_rig is not None:
            R, t = checked_transform(self.R_cam_from_rig, self.t_cam_from_rig,
                                     R_name=f"{self.camera_id}: R_cam_from_rig",
                                     t_name=f"{self.camera_id}: t_cam_from_rig")
            object.__setattr__(self, "R_cam_from_rig", R)
            object.__setattr__(self, "t_cam_from_rig", t)


@dataclass(frozen=True)
class SourceEntry:
    """Where the keys came from: a recording (kind "session", "video" or "images": its path, relative paths being
    relative to the project file's folder) or a live camera (kind "device": its index or device path, and the
    DeviceMode it was asked for, or None for the driver's); the camera it shows (None for a session, which names
    its own)."""

    kind: str
    path: str
    camera_id: str | None = None
    mode: DeviceMode | None = None

    def __post_init__(self):
        if self.kind not in SOURCE_KINDS:
            raise ValueError(f"source kind must be one of {', '.join(SOURCE_KINDS)}; got {self.kind!r}")
        if not isinstance(self.path, str) or not self.path:
            raise ValueError(f"source path must be a non-empty string, got {self.path!r}")
        if self.camera_id is not None and not isinstance(self.camera_id, str):
            raise ValueError(f"source camera_id must be a string or None, got {self.camera_id!r}")
        if self.mode is not None and (self.kind != "device" or not isinstance(self.mode, DeviceMode)):
            raise ValueError(f"only a device source has a mode (a DeviceMode), got {self.mode!r} for {self.kind!r}")


def resolve_path(path, folder=None) -> Path:
    """A file a project names, to open: a relative ``path`` joined to ``folder`` (the project file's folder),
    never to the current directory; an absolute path, or any path when ``folder`` is None (a project with no
    file yet), as it is."""
    path = Path(path)
    if folder is None or path.is_absolute():
        return path
    return Path(folder).absolute() / path


def resolve_source(entry: SourceEntry, project_file=None) -> SourceEntry:
    """``entry`` with the path to open: a recording's relative path joined to the folder of ``project_file`` (the
    project file the entry was read from, :func:`resolve_path`). Absolute paths, live cameras (an index or a
    device path) and any entry of a project with no file yet (``project_file`` None) come back as they are."""
    if entry.kind == "device" or project_file is None or Path(entry.path).is_absolute():
        return entry
    path = resolve_path(entry.path, Path(project_file).absolute().parent)
    return SourceEntry(entry.kind, str(path), entry.camera_id, entry.mode)


@dataclass(frozen=True)
class WorldFrame:
    """How the keys' world frame sits on the cameras: ``p_world = R_world_from_cam @ X_cam + t_world_from_cam``
    for the reference camera (None: the first camera). Default: that camera's frame turned so y is up."""

    reference_camera: str | None = None
    R_world_from_cam: np.ndarray = None
    t_world_from_cam: np.ndarray = None

    def __post_init__(self):
        R, t = checked_transform(R_WORLD_FROM_CAMERA_DEFAULT if self.R_world_from_cam is None
                                 else self.R_world_from_cam,
                                 np.zeros(3) if self.t_world_from_cam is None else self.t_world_from_cam,
                                 R_name="R_world_from_cam", t_name="t_world_from_cam")
        object.__setattr__(self, "R_world_from_cam", R)
        object.__setattr__(self, "t_world_from_cam", t)


def cameras_from_rig(rig):
    """Project cameras from a :class:`puppetcam.calibration.rig_file.RigCalibration` (its intrinsics and poses in
    the rig frame). Returns (cameras, rig_reference) for :class:`Project`."""
    cams = tuple(CameraEntry(c.camera_id, c.intrinsics, c.R_cam_from_rig, c.t_cam_from_rig) for c in rig.cameras)
    return cams, rig.reference


def definition_from_puppet(puppet: Puppet) -> dict:
    """The puppet-file dictionary of a :class:`Puppet`: its own file, parsed, when that file can be read and still
    gives exactly this figure; otherwise rebuilt from the values (angles back in degrees)."""
    src = Path(puppet.source) if puppet.source else None
    if src is not None and src.is_file():
        with open(src, "rb") as fh:
            doc = tomllib.load(fh)
        if same_puppet(puppet_from_dict(doc, source=str(src)), puppet):
            return doc
    return puppet_to_dict(puppet)


@dataclass(frozen=True)
class ProjectChange:
    """A project setting changed: ``attribute`` (one of :data:`Project.EVENTED`), its ``old`` and ``new`` value."""

    attribute: str
    old: object
    new: object


def _same(a, b):
    if a is b:
        return True
    try:
        return bool(a == b)
    except (ValueError, TypeError):  # values holding arrays compare element-wise
        return False


class Project(Observable):
    """Everything one animation needs, kept in one file.

    puppet_definition : the puppet file's contents as a dict (see docs/puppet-format.md); ``puppet`` is built from
    it. cameras : CameraEntry values; rig_reference : id of the rig frame's camera, when the rig is calibrated;
    sources : SourceEntry values; world : WorldFrame; timeline : a Timeline of this puppet (default: empty).
    fps : the frame rate of playback, key snapping and export; colour_profile : the marker colours learned for
    these cameras (a :class:`puppetcam.markers.ColourProfile`), None for the puppet's own colours;
    camera_colour_profiles : {camera id: ColourProfile}, colours learned for one camera, which take precedence
    over ``colour_profile`` for it (every camera sees hues a little differently).

    Observable: :meth:`subscribe` gets a :class:`ProjectChange` whenever one of :data:`EVENTED` is set to another
    value (the timeline sends its own events).
    """

    EVENTED = ("fps", "colour_profile", "camera_colour_profiles", "cameras", "sources", "world")

    def __init__(self, puppet_definition, *, name="", cameras=(), rig_reference=None, sources=(), world=None,
                 timeline=None, fps=DEFAULT_FPS, colour_profile=None, camera_colour_profiles=None,
                 source="<project>"):
        if not isinstance(puppet_definition, dict):
            raise ValueError(f"puppet_definition must be a dict, got {type(puppet_definition).__name__}")
        super().__init__()
        self.puppet_definition = copy.deepcopy(puppet_definition)
        self.puppet = puppet_from_dict(self.puppet_definition, source=source)
        self.name = str(name)
        self.cameras = cameras
        ids = [c.camera_id for c in self.cameras]
        if rig_reference is not None and rig_reference not in ids:
            raise ValueError(f"rig_reference {rig_reference!r} is not one of the cameras {ids}")
        self.rig_reference = rig_reference
        self.sources = sources
        self.world = WorldFrame() if world is None else world
        if self.world.reference_camera is not None and self.world.reference_camera not in ids:
            raise ValueError(f"world reference camera {self.world.reference_camera!r} is not one of {ids}")
        if timeline is None:
            timeline = Timeline(self.puppet)
        elif timeline.puppet.joint_names != self.puppet.joint_names:
            raise ValueError("the timeline is for a puppet with other joints than the project's")
        self.timeline = timeline
        self.fps = fps
        self.colour_profile = colour_profile
        self.camera_colour_profiles = camera_colour_profiles or {}

    def set_puppet(self, puppet: Puppet):
        """Use ``puppet`` (a measured figure: the same joints with other bone lengths and marker offsets) from now
        on: its definition is embedded (version 2 when it has marker offsets), the timeline animates it, and the
        subscribers get a ProjectChange("puppet"). ValueError, and nothing changed, when its joints or markers
        differ from the project's (the keys and the colour profiles are for those)."""
        if not isinstance(puppet, Puppet):
            raise ValueError(f"puppet must be a Puppet, got {type(puppet).__name__}")
        if puppet.marker_names != self.puppet.marker_names:
            raise ValueError(f"puppet {puppet.name!r} has other markers than the project's {self.puppet.name!r}")
        old = self.puppet
        definition = definition_from_puppet(puppet)
        rebuilt = puppet_from_dict(copy.deepcopy(definition), source=puppet.source or "<project>")
        self.timeline.use_puppet(rebuilt)  # raises before anything changed when the joints differ
        self.puppet_definition = definition
        self.puppet = rebuilt
        if not same_puppet(old, rebuilt):
            self._emit(ProjectChange("puppet", old, rebuilt))

    def _set(self, attribute, value):
        """Store a checked setting and tell the subscribers when it changed."""
        old = getattr(self, "_" + attribute, None)
        setattr(self, "_" + attribute, value)
        if not _same(old, value):
            self._emit(ProjectChange(attribute, old, value))

    @property
    def cameras(self):
        """CameraEntry values, unique camera ids."""
        return self._cameras

    @cameras.setter
    def cameras(self, cameras):
        cameras = tuple(cameras)
        for c in cameras:
            if not isinstance(c, CameraEntry):
                raise ValueError(f"cameras must be CameraEntry values, got {type(c).__name__}")
        ids = [c.camera_id for c in cameras]
        if len(set(ids)) != len(ids):
            raise ValueError(f"camera ids must be unique, got {ids}")
        self._set("cameras", cameras)

    @property
    def sources(self):
        """SourceEntry values: what the project captures from."""
        return self._sources

    @sources.setter
    def sources(self, sources):
        sources = tuple(sources)
        for s in sources:
            if not isinstance(s, SourceEntry):
                raise ValueError(f"sources must be SourceEntry values, got {type(s).__name__}")
        self._set("sources", sources)

    @property
    def world(self):
        """The WorldFrame the keys are placed in."""
        return self._world

    @world.setter
    def world(self, world):
        if not isinstance(world, WorldFrame):
            raise ValueError(f"world must be a WorldFrame, got {type(world).__name__}")
        self._set("world", world)

    @property
    def fps(self):
        return self._fps

    @fps.setter
    def fps(self, value):
        self._set("fps", check_fps(value))

    @property
    def colour_profile(self):
        return self._colour_profile

    @colour_profile.setter
    def colour_profile(self, profile):
        if profile is not None:
            if not isinstance(profile, ColourProfile):
                raise ValueError(f"colour_profile must be a ColourProfile or None, got {type(profile).__name__}")
            profile.check_joints(self.puppet.marker_names)
        self._set("colour_profile", profile)

    @property
    def camera_colour_profiles(self):
        """{camera id: ColourProfile}: colours learned for one camera (a copy; assign a new dict to change it)."""
        return dict(self._camera_colour_profiles)

    @camera_colour_profiles.setter
    def camera_colour_profiles(self, profiles):
        if not isinstance(profiles, dict):
            raise ValueError(f"camera_colour_profiles must be a dict of camera id -> ColourProfile, got "
                             f"{type(profiles).__name__}")
        for cam, profile in profiles.items():
            if not isinstance(cam, str) or not cam:
                raise ValueError(f"camera_colour_profiles: camera ids must be non-empty strings, got {cam!r}")
            if not isinstance(profile, ColourProfile):
                raise ValueError(f"camera_colour_profiles[{cam!r}] must be a ColourProfile, got "
                                 f"{type(profile).__name__}")
            try:
                profile.check_joints(self.puppet.marker_names)
            except ValueError as exc:
                raise ValueError(f"camera_colour_profiles[{cam!r}]: {exc}") from None
        self._set("camera_colour_profiles", dict(profiles))

    def profile_for(self, camera_id):
        """The colours to track camera ``camera_id`` with: its own, else the project's, else None (the puppet's)."""
        return self._camera_colour_profiles.get(camera_id, self._colour_profile)

    def check_setting(self, attribute, value):
        """Raise ValueError (and change nothing, telling nobody) when ``attribute`` cannot be set to ``value``."""
        if attribute not in self.EVENTED:
            raise ValueError(f"attribute must be one of {', '.join(self.EVENTED)}, got {attribute!r}")
        trial = copy.copy(self)
        trial._observers = []
        setattr(trial, attribute, value)

    def snapshot(self):
        """A copy to save while this project goes on being edited (in another thread): its values are all frozen
        (keys, cameras, sources, profile) or never changed in place, so only the timeline is new, holding the same
        keys."""
        copy_ = copy.copy(self)
        copy_._observers = []  # nobody watches the copy being saved
        copy_.timeline = Timeline(self.puppet, self.timeline.keys)
        return copy_

    @classmethod
    def for_puppet(cls, puppet: Puppet | str | os.PathLike, **kwargs) -> Project:
        """A new project for a puppet, holding only what it is given.

        The puppet's definition is embedded in the project (the project opens where the puppet file is gone).
        Cameras, sources and keys are empty unless passed: a project of a replay comes from
        :meth:`puppetcam.ReplayReport.to_project`, which passes the cameras, their intrinsics, the sources and
        the colour profiles.

        Parameters
        ----------
        puppet : Puppet, or str or os.PathLike
            The puppet, or the path of its TOML file (:func:`puppetcam.load_puppet` reads it).
        **kwargs
            The keyword options of :class:`Project`: ``name``, ``cameras`` (CameraEntry values),
            ``rig_reference``, ``sources`` (SourceEntry values), ``world``, ``timeline``, ``fps``,
            ``colour_profile``, ``camera_colour_profiles``.

        Returns
        -------
        Project

        Examples
        --------
        >>> import puppetcam
        >>> from puppetcam.project import CameraEntry, SourceEntry
        >>> project = puppetcam.Project.for_puppet(
        ...     puppetcam.default_puppet(), name="take1", fps=24,
        ...     cameras=[CameraEntry("cam0", puppetcam.default_intrinsics(640, 480))],
        ...     sources=[SourceEntry("video", "take1_cam0.avi", "cam0")])
        >>> project.puppet.name, [c.camera_id for c in project.cameras], len(project.timeline)
        ('mannequin-30cm', ['cam0'], 0)
        """
        if not isinstance(puppet, Puppet):
            puppet = load_puppet(puppet)
        return cls(definition_from_puppet(puppet), **kwargs)
