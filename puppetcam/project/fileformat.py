"""The project file: JSON, ``"format": "puppetcam.project"``, ``"version": 4`` (docs/project-format.md).

Version 1 files (no frame rate, colour profile, calibration file names or key review notes), version 2 files
(no colour profiles per camera) and version 3 files (no shot sets with the keys) still load, with those at their
defaults; saving writes version 4.

Saving builds the file-shaped dictionary (:func:`project_document`) and writes it atomically; loading checks
every field and raises :class:`puppetcam.FileFormatError` naming the file and the field. A key that cannot be
read stops the load: keys are never dropped silently. Floats are written with Python's shortest round-trip
repr, so save -> load gives back the same numbers bit for bit.
"""

from __future__ import annotations

import functools
import json
import math
import os
from pathlib import Path

import numpy as np

from .. import FileFormatError
from ..capture.device import DeviceMode
from ..calibration.sanity import read_intrinsics
from ..fields import FieldReader
from ..fileio import atomic_write_text, clean_stale_temp_files, read_json
from ..markers.profile import profile_document, profile_from_document
from ..timeline import INTERPOLATIONS, Keyframe, Timeline
from .shot_format import read_shots, shots_document
from .document import DEFAULT_FPS, MAX_FPS, CameraEntry, Project, SourceEntry, WorldFrame

AUTOSAVE_SUFFIX = ".autosave"

FORMAT = "puppetcam.project"
VERSION = 4
READS = (1, 2, 3, 4)
SUFFIX = ".puppetcam"
_INLINE = 80  # lists of numbers, and objects shorter than this many characters, go on one line


def _num(x):
    x = float(x)
    return None if math.isnan(x) else x


def _key_document(key: Keyframe, joint_names, hinge_joints):
    doc = {"time_s": key.time_s, "interpolation": key.interpolation,
           "root": {"q_wxyz": [float(v) for v in key.root_q_wxyz], "t_m": [float(v) for v in key.root_t_m]},
           "q_wxyz": {name: [float(v) for v in key.q_wxyz[i]] for i, name in enumerate(joint_names)},
           "hinge_rad": {joint_names[i]: float(key.hinge_rad[i]) for i in hinge_joints},
           "source_frames": list(key.source_frames), "rms_px": _num(key.rms_px)}
    if key.review:
        doc["review"] = key.review
    if key.shots is not None:
        doc["shots"] = shots_document(key.shots)
    doc["joint_std_deg"] = (None if np.all(np.isnan(key.joint_std_deg))
                            else {name: _num(key.joint_std_deg[i]) for i, name in enumerate(joint_names)})
    return doc


def _source_document(s: SourceEntry):
    doc = {"kind": s.kind, "path": s.path, "camera": s.camera_id}
    if s.mode is not None:
        doc["mode"] = {"width": s.mode.width, "height": s.mode.height, "fps": s.mode.fps, "fourcc": s.mode.fourcc}
    return doc


def project_document(project: Project) -> dict:
    """The file-shaped dictionary of a project (what :func:`save_project` serialises)."""
    names = project.puppet.joint_names
    hinges = [i for i, j in enumerate(project.puppet.joints) if j.dof == "hinge"]
    cameras = []
    for c in project.cameras:
        cam = {"id": c.camera_id, "width": c.intrinsics.width, "height": c.intrinsics.height,
               "K": c.intrinsics.K.tolist(), "dist": c.intrinsics.dist.tolist(),
               "calibrated": bool(c.intrinsics.calibrated)}
        if c.R_cam_from_rig is not None:
            cam["R_cam_from_rig"] = c.R_cam_from_rig.tolist()
            cam["t_cam_from_rig"] = c.t_cam_from_rig.tolist()
        if c.calibration_file is not None:
            cam["calibration_file"] = c.calibration_file
        cameras.append(cam)
    return {
        "format": FORMAT, "version": VERSION, "name": project.name, "fps": project.fps,
        "puppet": project.puppet_definition,
        "cameras": cameras, "rig_reference": project.rig_reference,
        "sources": [_source_document(s) for s in project.sources],
        "world": {"reference_camera": project.world.reference_camera,
                  "R_world_from_cam": project.world.R_world_from_cam.tolist(),
                  "t_world_from_cam": project.world.t_world_from_cam.tolist()},
        "colour_profile": None if project.colour_profile is None else profile_document(project.colour_profile),
        "camera_colour_profiles": {cam: profile_document(prof) for cam, prof in project.camera_colour_profiles.items()},
        "timeline": {"keys": [_key_document(k, names, hinges) for k in project.timeline.keys]},
    }


_name = functools.lru_cache(maxsize=4096)(json.dumps)  # object keys (joint names) repeat in every key frame


def _scalar(value):
    if type(value) is float and math.isfinite(value):
        return float.__repr__(value)  # what json.dumps writes, without its call
    return json.dumps(value, allow_nan=False)


def dumps(doc, indent=0):
    """JSON text of ``doc`` with short lists and objects kept on one line (readable, diffable). Built bottom-up,
    each value rendered once (a 900-key timeline: 30 ms)."""
    if not isinstance(doc, (dict, list)) or not doc:
        return _scalar(doc)
    if isinstance(doc, list) and not any(isinstance(v, (dict, list)) for v in doc):
        if all(type(v) is float and math.isfinite(v) for v in doc):  # the bulk of a file: what json.dumps writes
            return "[" + ", ".join(map(float.__repr__, doc)) + "]"
        return json.dumps(doc, allow_nan=False)  # numbers stay on one line however many
    pad, inner = " " * indent, " " * (indent + 2)
    if isinstance(doc, dict):
        parts = [f"{_name(k)}: {dumps(v, indent + 2)}" for k, v in doc.items()]
        opening, closing = "{", "}"
    else:
        parts = [dumps(v, indent + 2) for v in doc]
        opening, closing = "[", "]"
    if not any("\n" in part for part in parts):
        flat = opening + ", ".join(parts) + closing
        if len(flat) + indent <= _INLINE:
            return flat
    return opening + "\n" + ",\n".join(inner + part for part in parts) + "\n" + pad + closing


def project_text(project: Project) -> str:
    return dumps(project_document(project)) + "\n"


def same_project(a: Project, b: Project):
    """True when both projects would save to the same file (every key bit for bit)."""
    return project_document(a) == project_document(b)


def autosave_path(project_path):
    """``name.puppetcam`` -> ``name.puppetcam.autosave`` in the same folder."""
    p = Path(project_path)
    return p.with_name(p.name + AUTOSAVE_SUFFIX)


def discard_autosave(project_path):
    try:
        os.unlink(autosave_path(project_path))
    except FileNotFoundError:
        pass


def save_project(path: str | os.PathLike, project: Project, *, remove_autosave: bool = True) -> None:
    """Write the project file atomically (the old file stays intact until the new one is complete).

    Parameters
    ----------
    path : str or os.PathLike
        The project file, by convention ending in ``.puppetcam`` (docs/project-format.md).
    project : Project
        What to write: :meth:`puppetcam.ReplayReport.to_project` or :meth:`Project.for_puppet` make one.
    remove_autosave : bool, default True
        Remove the autosave beside the file, which is stale once the project is saved.

    Examples
    --------
    >>> import puppetcam
    >>> project = puppetcam.Project.for_puppet(puppetcam.default_puppet(), name="empty")
    >>> puppetcam.save_project("empty.puppetcam", project)
    >>> import json
    >>> json.load(open("empty.puppetcam"))["format"]
    'puppetcam.project'
    """
    atomic_write_text(path, project_text(project))
    if remove_autosave:
        discard_autosave(path)


# --- loading -----------------------------------------------------------------------------------------------------

MAX_PROJECT_BYTES = 512 * 2**20  # a day of keys at 30 fps is about 150 MB
MAX_TIME_S = 1e6  # about eleven days: a key time beyond it is a corrupt number, not an animation


def project_from_document(doc, *, path="<document>") -> Project:
    """The :class:`Project` of a parsed project document (versions 1 to 4); FileFormatError names the file and
    the field."""
    r = FieldReader(path)
    r.header(doc, FORMAT, READS, what="puppetcam project")
    name = r.string(doc, "name", default="", max_len=1000)
    puppet_doc = r.object(doc, "puppet")
    cameras = [_camera(r, c, f"cameras[{n}]") for n, c in enumerate(r.list(doc, "cameras", max_len=64))]
    sources = [_source(r, s_, f"sources[{n}]") for n, s_ in enumerate(r.list(doc, "sources", default=[],
                                                                             max_len=64))]
    w = r.object(doc, "world", default={})
    with r.checking("world"):
        world = WorldFrame(r.string(w, "reference_camera", "world", default=None),
                           r.rotation(w, "R_world_from_cam", "world", default=None),
                           r.array(w, "t_world_from_cam", "world", shape=(3,), lo=-1e6, hi=1e6, default=None))
    fps = r.number(doc, "fps", default=DEFAULT_FPS)
    if not 0 < fps <= MAX_FPS:
        raise r.fail("fps", f"must be in (0, {MAX_FPS:g}], got {fps!r}")
    try:
        project = Project(puppet_doc, name=name, cameras=cameras, sources=sources, world=world,
                          rig_reference=r.string(doc, "rig_reference", default=None), fps=fps, source=str(path))
    except FileFormatError as exc:  # a problem inside the embedded puppet: name it as the project's field
        raise r.fail(f"puppet.{exc.field}" if exc.field else "puppet", exc.problem) from None
    except ValueError as exc:
        raise r.fail("", str(exc)) from None
    markers = project.puppet.marker_names
    project.colour_profile = _colour_profile(r, doc.get("colour_profile"), "colour_profile", markers)
    per_camera = r.object(doc, "camera_colour_profiles", default={})
    project.camera_colour_profiles = {
        cam: _colour_profile(r, r.object(per_camera, cam, "camera_colour_profiles"),
                             f"camera_colour_profiles.{cam}", markers) for cam in per_camera}
    project.timeline = _timeline(r, r.object(doc, "timeline"), project.puppet)
    return project


def _camera(r, c, where):
    r.object(c, None, where)
    cam_id = r.string(c, "id", where, nonempty=True, max_len=200)
    intr = read_intrinsics(r, c, where)
    R = t = None
    if "R_cam_from_rig" in c or "t_cam_from_rig" in c:
        R = r.rotation(c, "R_cam_from_rig", where)
        t = r.array(c, "t_cam_from_rig", where, shape=(3,), lo=-1e4, hi=1e4)
    with r.checking(where):
        return CameraEntry(cam_id, intr, R, t, r.string(c, "calibration_file", where, default=None, nonempty=True))


def _source(r, s, where):
    r.object(s, None, where)
    mode = None
    m = r.object(s, "mode", where, default=None)
    if m is not None:
        mw = f"{where}.mode"
        mode_args = (r.integer(m, "width", mw, default=None, lo=1, hi=100_000),
                     r.integer(m, "height", mw, default=None, lo=1, hi=100_000),
                     r.number(m, "fps", mw, default=None, positive=True, hi=MAX_FPS),
                     r.string(m, "fourcc", mw, default=None, max_len=4))
        with r.checking(where):
            mode = DeviceMode(*mode_args)
    with r.checking(where):
        return SourceEntry(r.string(s, "kind", where), r.string(s, "path", where, max_len=4096),
                           r.string(s, "camera", where, default=None), mode)


def _colour_profile(r, doc, where, markers):
    if doc is None:
        return None
    try:
        profile = profile_from_document(doc, path=r.path)
    except FileFormatError as exc:  # the profile's own fields, named as the project's
        raise r.fail(f"{where}.{exc.field}" if exc.field else where, exc.problem) from None
    with r.checking(where):
        profile.check_joints(markers)
    return profile


def _timeline(r, tdoc, puppet):
    names = puppet.joint_names
    N = len(names)
    hinges = [i for i, j in enumerate(puppet.joints) if j.dof == "hinge"]
    keys = []
    seen = {}
    for n, k in enumerate(r.list(tdoc, "keys", "timeline")):
        where = f"timeline.keys[{n}]"
        r.object(k, None, where)
        time_s = r.number(k, "time_s", where, lo=-MAX_TIME_S, hi=MAX_TIME_S)
        mode = r.string(k, "interpolation", where, choices=INTERPOLATIONS)
        root = r.object(k, "root", where)
        qd = r.object(k, "q_wxyz", where)
        if set(qd) != set(names):
            missing, extra = sorted(set(names) - set(qd)), sorted(set(qd) - set(names))
            raise r.fail(f"{where}.q_wxyz", f"must give every joint of the puppet once (missing: {missing}, "
                                            f"not in the puppet: {extra})")
        q = np.array([r.array(qd, nm, f"{where}.q_wxyz", shape=(4,), lo=-2.0, hi=2.0) for nm in names])
        hd = r.object(k, "hinge_rad", where)
        want = {names[i] for i in hinges}
        if set(hd) != want:
            raise r.fail(f"{where}.hinge_rad", f"must give exactly the hinge joints {sorted(want)}, got {sorted(hd)}")
        hinge = np.zeros(N)
        for i in hinges:
            hinge[i] = r.number(hd, names[i], f"{where}.hinge_rad", lo=-1e3, hi=1e3)
        frames = r.list(k, "source_frames", where, default=[])
        frames = [r.integer(frames, i, f"{where}.source_frames", lo=0, hi=2**53) for i in range(len(frames))]
        rms = r.number(k, "rms_px", where, default=math.nan, lo=0.0)
        review = r.string(k, "review", where, default="", max_len=10000)
        shots = None
        if k.get("shots") is not None:
            shots = read_shots(r, k["shots"], f"{where}.shots", len(puppet.marker_joints))
        sd = r.object(k, "joint_std_deg", where, default=None)
        std = None
        if sd is not None:
            if set(sd) != set(names):
                raise r.fail(f"{where}.joint_std_deg", "must give every joint of the puppet once, or be null")
            std = np.array([r.number(sd, nm, f"{where}.joint_std_deg", default=math.nan, lo=0.0)
                            for nm in names])
        with r.checking(where):
            key = Keyframe(time_s, q, hinge, r.array(root, "q_wxyz", f"{where}.root", shape=(4,), lo=-2.0, hi=2.0),
                           r.array(root, "t_m", f"{where}.root", shape=(3,), lo=-1e6, hi=1e6),
                           mode, tuple(frames), rms, std, review, shots)
        for m, other in seen.items():
            if abs(other - time_s) <= 1e-6:
                raise r.fail(f"{where}.time_s", f"two keys at {time_s} s (timeline.keys[{m}] too)")
        seen[n] = time_s
        keys.append(key)
    with r.checking("timeline.keys"):
        return Timeline(puppet, keys)


def load_project(path: str | os.PathLike) -> Project:
    """Read a project file.

    Temporary files left beside it by saves that were interrupted are removed.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.puppetcam`` file (docs/project-format.md), as :func:`save_project` writes it.

    Returns
    -------
    Project
        The puppet, cameras, sources, world frame, colour profiles and timeline of the file.

    Raises
    ------
    puppetcam.FileFormatError
        The file is malformed; the message names the file and the field.

    Examples
    --------
    >>> import puppetcam
    >>> from puppetcam.project import CameraEntry
    >>> camera = CameraEntry("cam0", puppetcam.default_intrinsics(640, 480))
    >>> project = puppetcam.Project.for_puppet(puppetcam.default_puppet(), name="take1", cameras=[camera])
    >>> puppetcam.save_project("take1.puppetcam", project)
    >>> again = puppetcam.load_project("take1.puppetcam")
    >>> again.name, again.cameras[0].intrinsics.width, again.fps
    ('take1', 640, 30.0)
    >>> open("broken.puppetcam", "w").write("{")
    1
    >>> puppetcam.load_project("broken.puppetcam")
    Traceback (most recent call last):
    ...
    puppetcam.FileFormatError: broken.puppetcam: line 1: ...
    """
    path = Path(path)
    doc = read_json(path, what="project file", max_bytes=MAX_PROJECT_BYTES)
    clean_stale_temp_files(path)
    clean_stale_temp_files(autosave_path(path))
    return project_from_document(doc, path=path)
