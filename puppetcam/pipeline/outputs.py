"""Everything a replay leaves in its output folder: the project, the animation files, the per-frame table and
the pictures. Shared by ``puppetcam replay`` and ``puppetcam demo``."""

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


def write_outputs(report: ReplayReport, out_dir, *, name="animation", fps=30.0, height_m=None, overlay=None):
    """Write the replay's results into ``out_dir`` (created); returns {what: path}.

    overlay : an :class:`~puppetcam.export.overlay.OverlayVideo` that watched the replay (its videos and the
    best frame-set's pictures are listed too)
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    project = report.to_project(name=name)
    paths = {"project": out / f"{name}.puppetcam"}
    save_project(paths["project"], project)
    paths["frames"] = out / "frames.csv"
    atomic_write_text(paths["frames"], frames_csv(report))
    paths["plot"] = out / "fit_plot.png"
    write_png(paths["plot"], fit_plot([r.time_s for r in report.rows], [r.rms_px for r in report.rows],
                                      [r.iterations for r in report.rows], failed=[r.failed for r in report.rows],
                                      key_times=report.timeline.times,
                                      title=f"{report.source}: {report.frames} frame-sets, {len(report.timeline)} keys"))
    if len(report.timeline):
        paths["bvh"] = out / f"{name}.bvh"
        write_bvh(paths["bvh"], report.timeline, fps=fps, height_m=height_m)
        paths["gltf"] = out / f"{name}.gltf"
        write_gltf(paths["gltf"], report.timeline, fps=fps, height_m=height_m)
        paths["json"] = out / f"{name}.json"
        write_json(paths["json"], report.timeline, fps=fps, height_m=height_m)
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
