"""The project file: JSON, ``"format": "puppetcam.project"``, ``"version": 2`` (docs/project-format.md).

Version 1 files (no frame rate, colour profile, calibration file names or key review notes) still load, with
those at their defaults; saving writes version 2.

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
from ..fileio import atomic_write_text
from ..markers.profile import profile_document, profile_from_document
from ..model.camera import Intrinsics
from ..timeline import INTERPOLATIONS, Keyframe, Timeline
from .document import DEFAULT_FPS, MAX_FPS, CameraEntry, Project, SourceEntry, WorldFrame

AUTOSAVE_SUFFIX = ".autosave"

FORMAT = "puppetcam.project"
VERSION = 2
READS = (1, 2)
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


def save_project(path, project: Project, *, remove_autosave=True):
    """Write the project atomically (the old file stays intact until the new one is complete); then the autosave
    beside it is stale and is removed."""
    atomic_write_text(path, project_text(project))
    if remove_autosave:
        discard_autosave(path)


# --- loading -----------------------------------------------------------------------------------------------------

class _Reader:
    def __init__(self, path):
        self.path = path

    def fail(self, field, problem):
        return FileFormatError(self.path, field, problem)

    def get(self, d, key, where, kind, *, optional=False, default=None):
        if not isinstance(d, dict):
            raise self.fail(where, "must be a JSON object")
        if key not in d:
            if optional:
                return default
            raise self.fail(f"{where}.{key}" if where else key, "missing")
        value = d[key]
        if value is None and optional:
            return default
        if kind is float:
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        elif kind is int:
            ok = isinstance(value, int) and not isinstance(value, bool)
        else:
            ok = isinstance(value, kind)
        if not ok:
            names = {float: "a number", int: "an integer", str: "a string", list: "a list", dict: "an object",
                     bool: "true or false"}
            raise self.fail(f"{where}.{key}" if where else key, f"must be {names.get(kind, kind)}, got {value!r}")
        return value

    def array(self, value, shape, where, *, allow_null=False):
        try:
            a = np.array([np.nan if v is None else v for v in value] if allow_null else value, dtype=float)
        except (TypeError, ValueError):
            raise self.fail(where, f"must be numbers of shape {shape}") from None
        if a.shape != shape or not (allow_null or np.all(np.isfinite(a))):
            raise self.fail(where, f"must be finite numbers of shape {shape}, got {value!r}")
        return a


def _parse_text(path, data):
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FileFormatError(path, "", f"not UTF-8 text ({exc})") from None
    if not text.strip():
        raise FileFormatError(path, "", "the file is empty")
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        where = f"line {exc.lineno} column {exc.colno}"
        if exc.pos >= len(text.rstrip()):
            raise FileFormatError(path, "", f"the file ends early at {where}: truncated (an interrupted copy?)") \
                from None
        raise FileFormatError(path, "", f"not valid JSON at {where}: {exc.msg}") from None


def project_from_document(doc, *, path="<document>") -> Project:
    r = _Reader(path)
    if not isinstance(doc, dict):
        raise r.fail("", "must hold a JSON object")
    if doc.get("format") != FORMAT:
        raise r.fail("format", f"must be {FORMAT!r}, got {doc.get('format')!r}: not a puppetcam project")
    version = doc.get("version")
    if version not in READS or isinstance(version, bool):
        if isinstance(version, int) and not isinstance(version, bool) and version > VERSION:
            raise r.fail("version", f"the file is version {version}, written by a newer puppetcam; this one reads "
                                    f"versions up to {VERSION}: upgrade puppetcam to open it")
        raise r.fail("version", f"must be one of {', '.join(map(str, READS))}, got {version!r}")
    name = r.get(doc, "name", "", str, optional=True, default="")
    puppet_doc = r.get(doc, "puppet", "", dict)

    cameras = []
    for n, c in enumerate(r.get(doc, "cameras", "", list)):
        where = f"cameras[{n}]"
        cam_id = r.get(c, "id", where, str)
        try:
            intr = Intrinsics(r.array(r.get(c, "K", where, list), (3, 3), f"{where}.K"),
                              r.array(r.get(c, "dist", where, list), (len(c["dist"]),), f"{where}.dist"),
                              r.get(c, "width", where, int), r.get(c, "height", where, int),
                              calibrated=r.get(c, "calibrated", where, bool, optional=True, default=True))
            R = t = None
            if "R_cam_from_rig" in c or "t_cam_from_rig" in c:
                R = r.array(r.get(c, "R_cam_from_rig", where, list), (3, 3), f"{where}.R_cam_from_rig")
                t = r.array(r.get(c, "t_cam_from_rig", where, list), (3,), f"{where}.t_cam_from_rig")
            cameras.append(CameraEntry(cam_id, intr, R, t,
                                       r.get(c, "calibration_file", where, str, optional=True)))
        except ValueError as exc:
            if isinstance(exc, FileFormatError):
                raise
            raise r.fail(where, str(exc)) from None

    sources = []
    for n, s in enumerate(r.get(doc, "sources", "", list, optional=True, default=[])):
        where = f"sources[{n}]"
        try:
            mode = None
            if s.get("mode") is not None:
                m = r.get(s, "mode", where, dict)
                mode = DeviceMode(*(r.get(m, key, f"{where}.mode", kind, optional=True, default=default)
                                    for key, kind, default in (("width", int, None), ("height", int, None),
                                                               ("fps", float, None), ("fourcc", str, None))))
            sources.append(SourceEntry(r.get(s, "kind", where, str), r.get(s, "path", where, str),
                                       r.get(s, "camera", where, str, optional=True), mode))
        except ValueError as exc:
            if isinstance(exc, FileFormatError):
                raise
            raise r.fail(where, str(exc)) from None

    w = r.get(doc, "world", "", dict, optional=True, default={})
    try:
        world = WorldFrame(r.get(w, "reference_camera", "world", str, optional=True),
                           r.array(r.get(w, "R_world_from_cam", "world", list), (3, 3), "world.R_world_from_cam")
                           if "R_world_from_cam" in w else None,
                           r.array(r.get(w, "t_world_from_cam", "world", list), (3,), "world.t_world_from_cam")
                           if "t_world_from_cam" in w else None)
    except ValueError as exc:
        if isinstance(exc, FileFormatError):
            raise
        raise r.fail("world", str(exc)) from None

    fps = r.get(doc, "fps", "", float, optional=True, default=DEFAULT_FPS)
    if not 0 < fps <= MAX_FPS:
        raise r.fail("fps", f"must be in (0, {MAX_FPS:g}], got {fps!r}")
    profile = _colour_profile(r, doc.get("colour_profile"), path)
    try:
        project = Project(puppet_doc, name=name, cameras=cameras, sources=sources, world=world,
                          rig_reference=r.get(doc, "rig_reference", "", str, optional=True), fps=fps,
                          colour_profile=profile, source=str(path))
    except FileFormatError as exc:  # a problem inside the embedded puppet: name it as the project's field
        raise r.fail(f"puppet.{exc.field}" if exc.field else "puppet", exc.problem) from None
    except ValueError as exc:
        raise r.fail("", str(exc)) from None
    if profile is not None:
        unknown = sorted({j for c in profile.colours for j in c.joints} - set(project.puppet.marker_names))
        if unknown:
            raise r.fail("colour_profile", f"names joints without a marker on the project's puppet: {unknown}")
    project.timeline = _timeline(r, r.get(doc, "timeline", "", dict), project.puppet)
    return project


def _colour_profile(r, doc, path):
    if doc is None:
        return None
    try:
        return profile_from_document(doc, path=path)
    except FileFormatError as exc:  # the profile's own fields, named as the project's
        raise r.fail(f"colour_profile.{exc.field}" if exc.field else "colour_profile", exc.problem) from None


def _timeline(r, tdoc, puppet):
    names = puppet.joint_names
    N = len(names)
    hinges = [i for i, j in enumerate(puppet.joints) if j.dof == "hinge"]
    keys = []
    seen = {}
    for n, k in enumerate(r.get(tdoc, "keys", "timeline", list)):
        where = f"timeline.keys[{n}]"
        time_s = r.get(k, "time_s", where, float)
        mode = r.get(k, "interpolation", where, str)
        if mode not in INTERPOLATIONS:
            raise r.fail(f"{where}.interpolation", f"must be one of {', '.join(INTERPOLATIONS)}, got {mode!r}")
        root = r.get(k, "root", where, dict)
        qd = r.get(k, "q_wxyz", where, dict)
        if set(qd) != set(names):
            missing, extra = sorted(set(names) - set(qd)), sorted(set(qd) - set(names))
            raise r.fail(f"{where}.q_wxyz", f"must give every joint of the puppet once (missing: {missing}, "
                                            f"not in the puppet: {extra})")
        q = np.array([r.array(qd[nm], (4,), f"{where}.q_wxyz.{nm}") for nm in names])
        hd = r.get(k, "hinge_rad", where, dict)
        want = {names[i] for i in hinges}
        if set(hd) != want:
            raise r.fail(f"{where}.hinge_rad", f"must give exactly the hinge joints {sorted(want)}, got {sorted(hd)}")
        hinge = np.zeros(N)
        for i in hinges:
            hinge[i] = r.get(hd, names[i], f"{where}.hinge_rad", float)
        frames = r.get(k, "source_frames", where, list, optional=True, default=[])
        if not all(isinstance(f, int) and not isinstance(f, bool) for f in frames):
            raise r.fail(f"{where}.source_frames", f"must be a list of integers, got {frames!r}")
        rms = r.get(k, "rms_px", where, float, optional=True, default=math.nan)
        review = r.get(k, "review", where, str, optional=True, default="")
        sd = r.get(k, "joint_std_deg", where, dict, optional=True)
        std = None
        if sd is not None:
            if set(sd) != set(names):
                raise r.fail(f"{where}.joint_std_deg", "must give every joint of the puppet once, or be null")
            std = r.array([sd[nm] for nm in names], (N,), f"{where}.joint_std_deg", allow_null=True)
        try:
            key = Keyframe(time_s, q, hinge, r.array(r.get(root, "q_wxyz", f"{where}.root", list), (4,),
                                                     f"{where}.root.q_wxyz"),
                           r.array(r.get(root, "t_m", f"{where}.root", list), (3,), f"{where}.root.t_m"),
                           mode, tuple(frames), rms, std, review)
        except ValueError as exc:
            if isinstance(exc, FileFormatError):
                raise
            raise r.fail(where, str(exc)) from None
        for m, other in seen.items():
            if abs(other - time_s) <= 1e-6:
                raise r.fail(f"{where}.time_s", f"two keys at {time_s} s (timeline.keys[{m}] too)")
        seen[n] = time_s
        keys.append(key)
    try:
        return Timeline(puppet, keys)
    except ValueError as exc:
        raise r.fail("timeline.keys", str(exc)) from None


def load_project(path) -> Project:
    """Read a project file; :class:`puppetcam.FileFormatError` names the file and the problem."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise FileFormatError(path, "", "no such project file") from None
    return project_from_document(_parse_text(path, data), path=path)
