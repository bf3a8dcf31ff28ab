"""One take of a batch: replay a session into a temporary folder, then move it into place only when it succeeded.

The outputs are the files ``puppetcam replay`` writes (:func:`puppetcam.pipeline.outputs.write_outputs`), plus
the completion marker (:mod:`.marker`). They are written into ``.NAME.partial-HOST-PID-XXXX`` beside the take's
output folder and swapped in with renames once complete, so a take that fails (or a worker killed mid-take)
never leaves half a folder in place of finished outputs. With ``gather=True`` the take is written into a local
temporary folder and its files come back in the result, for the client to place into ``--out``
(:func:`place_gathered`): the worker then needs no access to ``--out``.
"""

from __future__ import annotations

import math
import os
import shutil
import socket
import tempfile
import time
import traceback
import uuid
from pathlib import Path

from ..capture.session import load_session
from ..fields import error_line
from ..fileio import process_alive
from .marker import MARKER_NAME, inputs_fingerprint, write_marker
from .spec import OUTPUT_NAME, TakeResult, TakeSpec


def worker_id():
    return f"{socket.gethostname()}:{os.getpid()}"


def run_take(spec: TakeSpec, *, progress=None, gather: bool = False) -> TakeResult:
    """Replay one take into its output folder (or, with ``gather``, into the result's ``files``).

    Parameters
    ----------
    spec : TakeSpec
        The take.
    progress : object with ``update(n)``, optional
        Advanced once per frame-set.
    gather : bool, default False
        Return the files instead of placing them in ``spec.out_dir``.

    Returns
    -------
    TakeResult
        ``status`` "done", or "failed" with ``error`` saying why: a take's failure is its result, never an
        exception, so a batch goes on with the other takes. Finished outputs already in ``spec.out_dir`` are
        left as they were when the take fails.
    """
    start = (time.perf_counter(), time.process_time())
    final = Path(spec.out_dir)
    try:
        if gather:
            with tempfile.TemporaryDirectory(prefix="puppetcam-take-") as tmp:
                result = _replay_into(spec, Path(tmp) / "take", progress, start)
                files = {p.relative_to(Path(tmp) / "take").as_posix(): p.read_bytes()
                         for p in sorted((Path(tmp) / "take").rglob("*")) if p.is_file()}
            return result.replace(files=files)
        final.parent.mkdir(parents=True, exist_ok=True)
        clean_abandoned(final)
        tmp = partial_folder(final)
        try:
            result = _replay_into(spec, tmp, progress, start)
            place(tmp, final)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        return result
    except Exception as exc:  # noqa: BLE001 - a take's failure is reported with the take, the batch goes on
        expected = isinstance(exc, (ValueError, OSError))  # bad input: its message says it all
        return TakeResult(spec.name, "failed", out_dir=str(final), seconds=time.perf_counter() - start[0],
                          error=error_line(exc) if expected else f"{type(exc).__name__}: {error_line(exc)}",
                          traceback="" if expected else traceback.format_exc(), worker=worker_id())


def _replay_into(spec, folder, progress, start):
    """Replay ``spec`` and write its outputs and marker into the new folder ``folder``; its TakeResult."""
    from ..export.overlay import OverlayVideo
    from ..pipeline import open_sources, replay
    from ..pipeline.outputs import write_outputs

    options = spec.options
    inputs = inputs_fingerprint(spec)  # before the replay: what the outputs are made from
    puppet, profiles = options.load(spec.puppet)
    sets_listed = load_session(spec.session).sets
    folder.mkdir(parents=True)
    overlay = None
    if options.overlay:
        _, _, ids = open_sources([spec.session], calibrations=options.calibrations)
        overlay = OverlayVideo(folder, puppet, ids, fps=options.fps)
    try:
        report = replay([spec.session], puppet, profile=profiles, progress=progress,
                        on_frame=overlay.add if overlay is not None else None, **options.replay_kwargs())
    finally:
        if overlay is not None:
            overlay.close()
    write_outputs(report, folder, name=OUTPUT_NAME, fps=options.fps, height_m=options.height_m, overlay=overlay,
                  bvh_names=options.bvh_names)
    result = TakeResult(spec.name, "done", out_dir=spec.out_dir, frames=report.frames, sets_listed=sets_listed,
                        keys=len(report.timeline), failed_frames=report.failed_frames,
                        fell_out_frames=report.fell_out_frames, mean_rms_px=report.mean_rms_px,
                        seconds=time.perf_counter() - start[0], cpu_seconds=time.process_time() - start[1],
                        warnings=take_warnings(report, sets_listed),
                        worker=worker_id())
    write_marker(folder, inputs=inputs, result=result)  # last: its presence says the folder is complete
    return result


def take_warnings(report, sets_listed):
    """What a replayed take had to work around, one line each: a session whose videos end early, cameras that
    fell out of frame-sets, the replay's own warnings."""
    out = []
    if report.frames < sets_listed:
        out.append(f"replayed {report.frames} of the {sets_listed} frame-sets its session.json lists: a video ends "
                   "early (truncated or damaged)")
    if report.fell_out_frames:
        out.append(f"{', '.join(report.fell_out_cameras)} fell out of {report.fell_out_frames} frame-sets (damaged, "
                   "truncated or lost video; solved from the other cameras, flagged in frames.csv)")
    return tuple(out) + tuple(report.warnings)


# --- placing a take's folder ---------------------------------------------------------------------------------

def partial_folder(final: Path) -> Path:
    """A new temporary folder name beside ``final`` (same file system, so the move is a rename)."""
    host, pid = socket.gethostname(), os.getpid()
    return final.parent / f".{final.name}.partial-{host}-{pid}-{uuid.uuid4().hex[:8]}"


def clean_abandoned(final: Path):
    """Remove what killed runs of this take left beside ``final`` on this host (their process is gone)."""
    host = socket.gethostname()
    for kind in ("partial", "old"):
        for p in final.parent.glob(f".{final.name}.{kind}-{host}-*"):
            pid = p.name[len(f".{final.name}.{kind}-{host}-"):].split("-", 1)[0]
            if pid.isdigit() and not process_alive(int(pid)):
                shutil.rmtree(p, ignore_errors=True)


def place(tmp: Path, final: Path):
    """Move the complete folder ``tmp`` to ``final``, replacing what is there: the old folder is renamed aside
    first and removed after, so ``final`` is always either the old outputs or the new ones."""
    old = None
    if final.exists():
        old = final.parent / f".{final.name}.old-{socket.gethostname()}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        os.replace(final, old)
    try:
        os.replace(tmp, final)
    except OSError:
        if old is not None:
            os.replace(old, final)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def place_gathered(result: TakeResult, final: Path) -> TakeResult:
    """Write a gathered take's files into ``final`` (the same temporary folder and swap as a worker's own
    writes); the result without its files."""
    final.parent.mkdir(parents=True, exist_ok=True)
    clean_abandoned(final)
    tmp = partial_folder(final)
    try:
        marker = result.files.get(MARKER_NAME)
        for name, data in result.files.items():
            if name == MARKER_NAME:
                continue
            path = tmp / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
        if marker is None:
            raise OSError(f"{result.name}: the worker sent no {MARKER_NAME}")
        (tmp / MARKER_NAME).write_bytes(marker)  # last, as the worker wrote it
        place(tmp, final)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return result.replace(files={}, out_dir=str(final))


def skipped_result(name, folder, doc) -> TakeResult:
    """The result of a take whose outputs were complete, with the figures its marker recorded."""
    r = doc.get("result", {})
    rms = r.get("mean_rms_px")
    return TakeResult(name, "skipped", out_dir=str(folder), frames=int(r.get("frames", 0)),
                      sets_listed=int(r.get("sets_listed", 0)), keys=int(r.get("keys", 0)),
                      failed_frames=int(r.get("failed_frames", 0)), fell_out_frames=int(r.get("fell_out_frames", 0)),
                      mean_rms_px=float(rms) if isinstance(rms, (int, float)) else math.nan,
                      warnings=tuple(str(w) for w in r.get("warnings", ())), worker=str(doc.get("worker", "")))
