"""A take's completion marker, ``batch.json`` in its output folder: written last, it says the outputs are complete.

It records what decided the outputs (the replay options, and a fingerprint of the session, the puppet, the colour
profiles and the calibrations), the files written with their sizes, and the take's figures. A take is complete
when its marker reads, its inputs match the ones a rerun would use, and every file it lists is there at its size.
"""

from __future__ import annotations

import hashlib
import time
from pathlib import Path

from ..capture.session import MANIFEST_NAME, load_session
from ..fields import FieldReader
from ..fileio import atomic_write_json, read_versioned_json

MARKER_NAME = "batch.json"
MARKER_FORMAT = "puppetcam.batch-take"
MARKER_VERSION = 1


def _sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def inputs_fingerprint(spec) -> dict:
    """What a replay of ``spec`` depends on besides the code: its options, the session's manifest (hash) and
    videos (sizes), and the hashes of the puppet, colour profile and calibration files. JSON-ready."""
    session = Path(spec.session)
    videos = {}
    try:
        for cam in load_session(session).cameras:
            videos[cam.camera_id] = cam.video.stat().st_size if cam.video.is_file() else None
    except (OSError, ValueError):
        videos = None  # an unreadable session is never complete; the take reports why when it runs
    opts = spec.options
    return {
        "session": str(session),
        "manifest_sha256": _sha256(session / MANIFEST_NAME) if (session / MANIFEST_NAME).is_file() else None,
        "video_bytes": videos,
        "puppet": spec.puppet,
        "puppet_sha256": _sha256(spec.puppet),
        "colours_sha256": [_sha256(p) for p in opts.colours] if opts.colours else None,
        "calibrations_sha256": [None if p is None else _sha256(p) for p in opts.calibrations]
        if opts.calibrations else None,
        "options": opts.identity(),
    }


def write_marker(folder, *, inputs, result) -> None:
    """Write the marker into ``folder`` listing every file in it (and below it) with its size."""
    folder = Path(folder)
    files = {p.relative_to(folder).as_posix(): p.stat().st_size for p in sorted(folder.rglob("*"))
             if p.is_file() and p.name != MARKER_NAME}
    figures = {k: getattr(result, k) for k in ("frames", "sets_listed", "keys", "failed_frames", "fell_out_frames",
                                                "mean_rms_px", "seconds")}
    if figures["mean_rms_px"] != figures["mean_rms_px"]:  # NaN (no frame solved): JSON has none
        figures["mean_rms_px"] = None
    atomic_write_json(folder / MARKER_NAME, {
        "format": MARKER_FORMAT, "version": MARKER_VERSION, "inputs": inputs, "files": files,
        "result": {**figures, "warnings": list(result.warnings)},
        "worker": result.worker,
        "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())})


def check_complete(folder, inputs) -> tuple[bool, str, dict | None]:
    """(complete, why not, the marker's document) for the output folder of a take whose inputs are ``inputs``."""
    folder = Path(folder)
    path = folder / MARKER_NAME
    if not folder.exists():
        return False, "not replayed yet", None
    if not path.is_file():
        return False, f"no {MARKER_NAME} (not written by puppetcam batch, or not finished)", None
    try:
        doc = read_versioned_json(path, MARKER_FORMAT, MARKER_VERSION, what="batch marker")
        r = FieldReader(path)
        files = r.object(doc, "files")
        r.object(doc, "result")
    except ValueError as exc:
        return False, f"unreadable marker ({exc})", None
    if doc.get("inputs") != inputs:
        changed = sorted(k for k in set(inputs) | set(doc.get("inputs") or {})
                         if (doc.get("inputs") or {}).get(k) != inputs.get(k))
        return False, f"replayed with other inputs ({', '.join(changed)} changed)", doc
    for name, size in files.items():
        p = folder / name
        if not p.is_file() or p.stat().st_size != size:
            return False, f"{name} is missing or changed", doc
    return True, "", doc
