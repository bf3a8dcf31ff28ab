"""Everything a replay leaves in its output folder: the project, the animation files, the per-frame table and
the pictures. Shared by ``puppetcam replay`` and ``puppetcam demo``; ``puppetcam shots`` writes the same project
and animation files with a per-shot table instead."""

from __future__ import annotations

import csv
import io
from pathlib import Path

from ..export.bvh import write_bvh
from ..export.gltf import write_gltf
from ..export.plot import fit_plot, write_png
from ..export.tables import write_json
from ..fileio import atomic_write_text
from ..project import save_project
from .replay import ReplayReport
from .shot_keys import ShotsReport


def frames_csv(report: ReplayReport) -> str:
    """One row per frame-set: index, time, RMS, iterations, failed, reason, the cameras that fell out of it and
    the tracker's notes on its images."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["frame", "time_s", "rms_px", "iterations", "failed", "reason", "fell_out", "notes"])
    for r in report.rows:
        w.writerow([r.index, f"{r.time_s:.4f}", "" if r.rms_px != r.rms_px else f"{r.rms_px:.4f}", r.iterations,
                    int(r.failed), r.reason, " ".join(r.fell_out), "; ".join(r.notes)])
    return buf.getvalue()


def write_project(project, out_dir, *, name="animation", fps=30.0, height_m=None, bvh_names="puppet"):
    """Save ``project`` into ``out_dir`` (created) as ``name.puppetcam``, and when it has keys its timeline as
    BVH (its joints named by the convention ``bvh_names``: :mod:`puppetcam.export.names`), glTF and a JSON table;
    returns {what: path}."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"project": out / f"{name}.puppetcam"}
    save_project(paths["project"], project)
    if len(project.timeline):
        paths["bvh"] = out / f"{name}.bvh"
        write_bvh(paths["bvh"], project.timeline, fps=fps, height_m=height_m, names=bvh_names)
        paths["gltf"] = out / f"{name}.gltf"
        write_gltf(paths["gltf"], project.timeline, fps=fps, height_m=height_m)
        paths["json"] = out / f"{name}.json"
        write_json(paths["json"], project.timeline, fps=fps, height_m=height_m)
    return paths


def shots_csv(report: ShotsReport) -> str:
    """One row per shot: its pose, file, markers found, whether it was solved, its RMS in the joint fit, a note;
    and its pose's verdict (held, moved, one view, not keyed)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["pose", "file", "markers", "used", "rms_px", "note", "pose_verdict"])
    verdicts = {p.name: p.verdict for p in report.poses}
    for r in report.rows:
        w.writerow([r.pose, r.file, r.markers, int(r.used), "" if r.rms_px != r.rms_px else f"{r.rms_px:.4f}",
                    r.note, verdicts[r.pose]])
    return buf.getvalue()


def write_shot_outputs(report: ShotsReport, out_dir, *, name="shots", fps=30.0, height_m=None, bvh_names="puppet"):
    """Write a keyed shot folder's results into ``out_dir``: the project (keys with their shot sets), the
    animation files and ``shots.csv``; returns {what: path}. Key the folder with ``project_dir=out_dir`` so the
    shot sources are relative to the project."""
    out = Path(out_dir)
    paths = write_project(report.to_project(name=name, fps=fps), out, name=name, fps=fps, height_m=height_m,
                          bvh_names=bvh_names)
    paths["shots"] = out / "shots.csv"
    atomic_write_text(paths["shots"], shots_csv(report))
    return paths


def write_outputs(report: ReplayReport, out_dir, *, name="animation", fps=30.0, height_m=None, overlay=None,
                  bvh_names="puppet"):
    """Write the replay's results into ``out_dir`` (created); returns {what: path}.

    overlay : an :class:`~puppetcam.export.overlay.OverlayVideo` that watched the replay (its videos and the
    best frame-set's pictures are listed too)
    """
    out = Path(out_dir)
    # the project keeps the frame rate its animation files were written at
    animation = write_project(report.to_project(name=name, fps=fps), out, name=name, fps=fps, height_m=height_m,
                              bvh_names=bvh_names)
    paths = {"project": animation.pop("project")}  # listed in the order replay always printed them
    paths["frames"] = out / "frames.csv"
    atomic_write_text(paths["frames"], frames_csv(report))
    paths["plot"] = out / "fit_plot.png"
    write_png(paths["plot"], fit_plot([r.time_s for r in report.rows], [r.rms_px for r in report.rows],
                                      [r.iterations for r in report.rows], failed=[r.failed for r in report.rows],
                                      key_times=report.timeline.times,
                                      title=f"{report.source}: {report.frames} frame-sets, {len(report.timeline)} keys"))
    paths.update(animation)
    if overlay is not None:
        for cid, path in zip(report.camera_ids, overlay.paths):
            if path.is_file():
                paths[f"overlay video {cid}"] = path
        if overlay.snapshot:
            for cid, img in zip(report.camera_ids, overlay.snapshot):
                if img is not None:
                    paths[f"overlay picture {cid}"] = out / f"overlay_{cid}.png"
                    write_png(paths[f"overlay picture {cid}"], img)
    return paths
