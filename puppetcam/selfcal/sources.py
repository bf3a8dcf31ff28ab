"""Frame-sets for the measurement from what the animator recorded: a session (or videos) of the puppet held in
several poses, or a shot folder (one held pose per folder entry).

A recording is detected and tracked the way ``puppetcam replay`` does it (with the template puppet); the frames
where every marker stayed still for a while are a held pose, and their median points one frame-set (the median
of ``min_frames`` or more frames also lowers the detector's noise). A shot folder is detected and solved per pose
as ``puppetcam shots`` does (:func:`puppetcam.pipeline.shot_keys.key_shots`); each pose's shots are a frame-set.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ..model.puppet import Puppet

STILL_PX = 1.0  # a marker that moves less than this between frames is held
MIN_HELD_FRAMES = 5
MIN_SEEN = 4  # markers a camera must see for a frame to count


def held_runs(points, *, still_px=STILL_PX, min_frames=MIN_HELD_FRAMES):
    """The held poses of a tracked sequence as frame ranges.

    points : ndarray, shape (T, C, M, 2), NaN where unseen.
    Returns a list of slices: the runs of at least ``min_frames`` frames in which no seen marker moved more than
    ``still_px`` from one frame to the next.
    """
    pts = np.asarray(points, dtype=float)
    T = pts.shape[0]
    still = np.zeros(T, dtype=bool)
    for t in range(1, T):
        d = np.linalg.norm(pts[t] - pts[t - 1], axis=-1)
        both = np.isfinite(d)
        enough = both.sum(axis=-1).max() >= MIN_SEEN if both.size else False
        still[t] = bool(enough) and bool(np.all(d[both] <= still_px))
    out, start = [], None
    for t in range(T + 1):
        if t < T and still[t]:
            if start is None:
                start = t - 1
            continue
        if start is not None and t - start >= min_frames:
            out.append(slice(start, t))
        start = None
    return out


def held_median(run_points, run_values=None):
    """The per-marker median of one held run: run_points (N, C, M, 2) -> (C, M, 2), NaN where a marker was
    seen in under half the frames; with ``run_values`` (N, C, M) (the detections' rim coverage, say) also their
    median over the frames where the marker was seen, (C, M)."""
    run = np.asarray(run_points, dtype=float)
    seen = np.isfinite(run).all(axis=-1)
    med = np.nanmedian(np.where(seen[..., None], run, np.nan), axis=0) if seen.any() else run[0].copy()
    rare = seen.mean(axis=0) < 0.5
    med[rare] = np.nan
    if run_values is None:
        return med
    vals = np.where(seen, np.asarray(run_values, dtype=float), np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns: unseen markers stay NaN
        value = np.nanmedian(vals, axis=0)
    value[rare] = np.nan
    return med, value


def held_frame_sets(points, *, still_px=STILL_PX, min_frames=MIN_HELD_FRAMES):
    """The held poses of a tracked sequence.

    points : ndarray, shape (T, C, M, 2), NaN where unseen.
    Returns a list of (C, M, 2): per run of :func:`held_runs`, the per-marker median (:func:`held_median`).
    """
    pts = np.asarray(points, dtype=float)
    return [held_median(pts[run]) for run in held_runs(pts, still_px=still_px, min_frames=min_frames)]


def from_recording(paths, template: Puppet, *, calibrations=None, profile=None, progress=None):
    """(frame-sets, coverage, cameras, camera ids) of a recorded session folder or videos (one per camera).

    Each frame-set is (1, C, M, 2), the median of a held run; its coverage (1, C, M) is the median rim coverage
    of the detections behind it (see :func:`puppetcam.selfcal.weights.noise_scales`); cameras are the
    recording's intrinsics (its calibration, else the guess)."""
    from ..pipeline.replay import replay

    seq, cov = [], []

    def keep(fit, images, cameras):
        seq.append(np.array(fit.points_px, dtype=float))
        cov.append(np.full(fit.points_px.shape[:2], np.nan) if fit.coverage is None else fit.coverage)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the template is not the puppet: the replay's fit warnings do not apply
        report = replay(paths, template, calibrations=calibrations, profile=profile, on_frame=keep, progress=progress)
    if not seq:
        raise ValueError(f"{paths}: no frames")
    pts, covs = np.stack(seq), np.stack(cov)
    sets, coverage = [], []
    for run in held_runs(pts):
        med, seen = held_median(pts[run], covs[run])
        sets.append(med[None])
        coverage.append(seen[None])
    return sets, coverage, tuple(report.cameras), tuple(report.camera_ids)


def from_shot_folder(path, template: Puppet, *, calibrations=None, profile=None, progress=None):
    """(frame-sets, coverage, cameras, camera ids) of a shot folder: per held pose its shots, (S, C, M, 2), and
    their detections' rim coverage (S, C, M), NaN where a camera took no shot or a marker was not found."""
    from ..pipeline.shot_keys import key_shots

    report = key_shots(Path(path), template, profile=profile, calibrations=calibrations, progress=progress)
    ids = list(report.camera_ids)
    M = len(template.marker_joints)
    sets, coverage = [], []
    for pose in report.poses:
        if pose.key is None or pose.key.shots is None:
            continue
        shots = pose.key.shots
        arr = np.full((len(shots), len(ids), M, 2), np.nan)
        cov = np.full((len(shots), len(ids), M), np.nan)
        for s, shot in enumerate(shots):
            arr[s, ids.index(shot.camera_id)] = shot.points_px
            if len(pose.coverage) == len(shots):  # the shot set holds the files solved, in their order
                cov[s, ids.index(shot.camera_id)] = pose.coverage[s]
        sets.append(arr)
        coverage.append(cov)
    return sets, coverage, tuple(report.cameras), tuple(ids)


def is_shot_folder(path):
    """A folder of shots (a shots.json manifest or images) rather than a recorded session."""
    from ..capture.manifest import MANIFEST_NAME
    from ..shots.folder import IMAGE_SUFFIXES, MANIFEST_NAME as SHOTS_MANIFEST

    p = Path(path)
    if not p.is_dir() or (p / MANIFEST_NAME).is_file():
        return False
    return (p / SHOTS_MANIFEST).is_file() or any(q.suffix.lower() in IMAGE_SUFFIXES for q in p.rglob("*"))
