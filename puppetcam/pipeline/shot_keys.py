"""Keying a shot folder: every shot detected, each held pose's shots solved together, one key per pose.

A shot folder (:mod:`puppetcam.shots.folder`) names which stills (or video frames) are shots of which held pose.
Each shot is read and detected with its camera's colours; a shot with no marker found is skipped with a note;
each pose's remaining shots become a :class:`~puppetcam.shots.ShotSet` solved by
:func:`~puppetcam.shots.solve_shots` (a pose left with one shot is solved as one view, and said so), and the
held-pose check's verdict is kept. Each key carries its shot set, its frame sources relative to the project's
folder, so :func:`puppetcam.pipeline.reshoot.resolve_key` can solve it again later.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..calibration.yaml_io import load_intrinsics
from ..markers.detector import MarkerDetector
from ..markers.profile import default_profile
from ..model.camera import default_intrinsics
from ..model.puppet import Puppet
from ..project import CameraEntry, Project
from ..shots import FrameSource, Shot, ShotSet, ShotsResult, solve_shots
from ..shots.folder import ShotFolder, load_shot_folder
from ..timeline import Keyframe, Timeline, keyframe_from_solve
from .replay import _as_paths, camera_profiles, project_profiles
from .reshoot import MissingShotFrame, read_frame


@dataclass(frozen=True)
class ShotRow:
    """One shot's line in the report: its pose, its file (as the folder names it), the markers found, whether
    it was solved with its pose, its RMS in the joint fit (NaN when not solved) and a note."""

    pose: str
    file: str
    markers: int
    used: bool
    rms_px: float
    note: str = ""


@dataclass(frozen=True)
class PoseKey:
    """One held pose: ``name``, the ``key`` made (None when it could not be keyed), the ``result`` of its shots'
    joint fit (None when there was nothing to fit), the ``files`` solved (in shot-set order), ``note``, and
    ``coverage``: per file solved the share of each marker's rim its detection saw, (M,) NaN where not found
    (what the puppet's measurement weighs partly covered markers by)."""

    name: str
    key: Keyframe | None
    result: ShotsResult | None
    files: tuple
    note: str = ""
    coverage: tuple = ()

    @property
    def verdict(self):
        """A few words for the summary: held, moved (between which files, which markers), one view, failed."""
        if self.result is None or self.key is None:
            return self.note
        if self.result.single_view:
            return "one shot: solved as one view (limbs may point toward or away from the camera)"
        if self.result.moved:
            return "; ".join(f"the puppet moved between {self.files[m.shots[0]]} and {self.files[m.shots[1]]} "
                             f"({', '.join(m.joints)})" for m in self.result.moved)
        return "held"


@dataclass(frozen=True)
class ShotsReport:
    """What keying a shot folder made: ``timeline`` (one key per keyed pose), ``poses`` (PoseKey per pose, in
    the folder's order), ``rows`` (ShotRow per shot), ``cameras`` and ``camera_ids``, ``folder`` (the
    ShotFolder), ``profiles`` (per camera its colour profile, None: the puppet's) and ``notes``."""

    timeline: Timeline
    poses: tuple
    rows: tuple
    cameras: tuple
    camera_ids: tuple
    folder: ShotFolder
    profiles: tuple = ()
    notes: tuple = ()

    @property
    def keyed(self):
        return sum(p.key is not None for p in self.poses)

    def summary(self):
        """A short table: per pose its shots, the ones solved, the joint fit's RMS and the held-pose verdict."""
        lines = [f"{'pose':<12}{'shots':>6}{'used':>6}{'RMS px':>8}  verdict"]
        for p in self.poses:
            n = sum(r.pose == p.name for r in self.rows)
            rms = f"{p.result.result.rms_px:.2f}" if p.key is not None else "-"
            lines.append(f"{p.name:<12}{n:>6}{len(p.files):>6}{rms:>8}  {p.verdict}")
        lines.append(f"{'keys':<12}{self.keyed} of {len(self.poses)} poses")
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)

    def to_project(self, *, name: str = "shots", fps: float | None = None) -> Project:
        """The keys as a :class:`~puppetcam.project.Project`: the puppet, the timeline (each key with its shot
        set), every camera with the intrinsics it was solved with and the colour profiles. No sources: the
        keys' shot sets name their own files."""
        shared, own = project_profiles(self.camera_ids, self.profiles)
        extra = {} if fps is None else {"fps": fps}
        return Project.for_puppet(self.timeline.puppet, name=name, timeline=self.timeline,
                                  cameras=[CameraEntry(cid, cam, *self.folder.rig_poses.get(cid, (None, None)))
                                           for cid, cam in zip(self.camera_ids, self.cameras)],
                                  colour_profile=shared, camera_colour_profiles=own, **extra)


def _relative(path: Path, project_dir):
    """``path`` as the project's shot source: relative to ``project_dir`` (a project moved with its shots still
    finds them), absolute when there is no project folder or no relative path (another drive)."""
    if project_dir is None:
        return str(path)
    try:
        return Path(os.path.relpath(path, Path(project_dir).absolute())).as_posix()
    except ValueError:
        return str(path)


def _intrinsics(folder: ShotFolder, calibrations):
    """Per camera id the Intrinsics from ``calibrations`` (one YAML for every camera or one per camera), else
    the folder's calibration file, else None (the 60 degree guess at the first image's size)."""
    ids = folder.camera_ids
    given = None if calibrations is None else _as_paths(calibrations, name="calibrations")
    if given is not None and len(given) == 1:
        given = given * len(ids)
    if given is not None and len(given) != len(ids):
        raise ValueError(f"{len(given)} calibration(s) for the {len(ids)} cameras of {folder.folder} "
                         f"({', '.join(ids)}): give one for all cameras or one per camera, in that order")
    out, origin = {}, {}
    for n, cid in enumerate(ids):
        path = given[n] if given is not None else folder.calibrations[cid]
        if path is None:
            out[cid], origin[cid] = None, "the 60 degree guess"
            continue
        path = Path(path) if given is not None or Path(path).is_absolute() else folder.folder / path
        out[cid], origin[cid] = load_intrinsics(path), str(path)
    return out, origin


def key_shots(source, puppet: Puppet, *, profile=None, calibrations=None, key_step_s=1.0, project_dir=None,
              options=None, held=None, progress=None) -> ShotsReport:
    """Detect, solve and key every held pose of a shot folder.

    Parameters
    ----------
    source : str, os.PathLike or ShotFolder
        The shot folder (see :mod:`puppetcam.shots.folder` for its layouts).
    puppet : Puppet
        The puppet in the shots.
    profile : ColourProfile or sequence of ColourProfile, optional
        The marker colours, one for every camera or one per camera (in the folder's camera order).
    calibrations : path or list of paths, optional
        Intrinsics YAML, one for every camera or one per camera; default: the folder's, else a 60 degree field
        of view guess at the first image's size.
    key_step_s : float, default 1.0
        Seconds between the keys of consecutive poses.
    project_dir : path, optional
        The folder the project will be saved in: the keys' shot sources are written relative to it (default:
        absolute paths).
    options, held : SolverOptions, HeldPoseOptions, optional
        The solver's and the held-pose check's settings.
    progress : object with ``update(n, postfix=...)``, optional
        Advanced once per shot.

    Returns
    -------
    ShotsReport
        The timeline, per pose its key and joint fit, per shot its detection.

    Raises
    ------
    ValueError
        Not a shot folder, calibrations or profiles that do not match the cameras, an image of another size than
        its camera's calibration (the message names the file).
    FileNotFoundError
        A shot's file is gone or unreadable (the message names it, its pose and its place there).
    """
    if not (isinstance(key_step_s, (int, float)) and math.isfinite(key_step_s) and key_step_s > 0):
        raise ValueError(f"key_step_s must be a positive number of seconds, got {key_step_s!r}")
    folder = source if isinstance(source, ShotFolder) else load_shot_folder(source)
    ids = folder.camera_ids
    cams, origin = _intrinsics(folder, calibrations)
    profiles = camera_profiles(profile, len(ids), puppet)
    detectors = {cid: MarkerDetector(p or default_profile(puppet), puppet.marker_names) for cid, p in zip(ids, profiles)}
    rows, poses, keys, notes = [], [], [], []
    rig = folder.rig  # the manifest's locked rig: its shots of one moment solve as one block
    for n_pose, pose in enumerate(folder.poses):
        shots, files, coverage, pose_rows = [], [], [], []
        for sf in pose.shots:
            path = folder.path_of(sf)
            label = sf.path if not sf.frame else f"{sf.path}#{sf.frame}"
            try:
                image = read_frame(FrameSource(str(path), sf.frame), sf.camera, index=len(pose_rows))
            except MissingShotFrame as exc:  # its message speaks of re-solving a key: say which shot of the folder
                raise FileNotFoundError(f"{exc.path}: cannot read shot {len(pose_rows) + 1} of pose {pose.name!r}: "
                                        f"{exc.reason}") from None
            h, w = image.shape[:2]
            if cams[sf.camera] is None:
                cams[sf.camera] = default_intrinsics(w, h)
            cam = cams[sf.camera]
            if (w, h) != (cam.width, cam.height):
                raise ValueError(f"{path}: the image is {w}x{h} but camera {sf.camera!r} ({origin[sf.camera]}) is "
                                 f"{cam.width}x{cam.height}: give the calibration made at this size (--calibration)")
            detection = detectors[sf.camera].detect(image)
            points = detection.points_px
            found = int(np.isfinite(points[:, 0]).sum())
            if found == 0:
                pose_rows.append(ShotRow(pose.name, label, 0, False, math.nan, "no marker found: skipped"))
                notes.append(f"{path}: no marker found: skipped (is the puppet in the picture, are the colours "
                             "right? --colours)")
            else:
                source_path = _relative(path, project_dir)
                shots.append(Shot(points, sf.camera, cam, FrameSource(source_path, sf.frame), sf.moment))
                files.append(label)
                coverage.append(np.where(np.isfinite(points[:, 0]), detection.coverage, np.nan))
                pose_rows.append(ShotRow(pose.name, label, found, True, math.nan))
            if progress is not None:
                progress.update(1, postfix=pose.name)
        result, key, note = None, None, ""
        if not shots:
            note = "no shot with markers: not keyed"
        else:
            shot_set = ShotSet(tuple(shots))
            result = solve_shots(puppet, shot_set, options=options, held=held, rig=rig)
            if not result:
                note = f"not keyed: {result.message}"
            else:
                key = keyframe_from_solve(n_pose * float(key_step_s), result.result)
                review = "" if not (result.single_view or result.moved) else result.message
                key = key.replace(shots=shot_set, review=review)
                keys.append(key)
                if result.single_view:
                    notes.append(f"{pose.name}: {result.message}")
                pose_rows = _with_rms(pose_rows, result)
        poses.append(PoseKey(pose.name, key, result, tuple(files), note, tuple(coverage)))
        rows += pose_rows
    cameras = tuple(cams[cid] if cams[cid] is not None else default_intrinsics(640, 480) for cid in ids)
    return ShotsReport(Timeline(puppet, keys), tuple(poses), tuple(rows), cameras, ids, folder, tuple(profiles),
                       tuple(notes))


def _with_rms(rows, result: ShotsResult):
    """The rows of the solved shots with their RMS in the joint fit (per shot: its markers' residuals)."""
    res = np.asarray(result.result.residuals_px, dtype=float)  # (S, M) pixels, NaN where missing
    out, s = [], 0
    for r in rows:
        if r.used:
            err = res[s][np.isfinite(res[s])]
            rms = float(np.sqrt(np.mean(err ** 2))) if err.size else math.nan
            out.append(ShotRow(r.pose, r.file, r.markers, True, rms, r.note))
            s += 1
        else:
            out.append(r)
    return out
