"""File > Load camera calibration: one camera's intrinsics YAML, and the capture restarting with it. Used by the
File menu and by the ChArUco calibration dialog's "Use for this camera"."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from PyQt6.QtWidgets import QInputDialog

from puppetcam.calibration.yaml_io import load_intrinsics

from .file_prompt import open_and_load
from .sources_dialog import start_sources


def load_camera_calibration(window, camera_id=None, path=None):
    """File > Load camera calibration: an intrinsics YAML for one camera (asks which camera and which file when
    not given), then the capture restarts with it the way opening a source does. A file that cannot be read is
    reported and the capture goes on unchanged. Returns True when the capture restarted."""
    spec, packet = window.spec, window.packet
    if spec is None:
        window.inform("Load camera calibration", "Calibrations apply to a source opened from files or cameras; "
                                                 "there is none.")
        return False
    ids = list(packet.camera_ids) if packet is not None else [f"cam{c}" for c in range(_n_cameras(spec))]
    if camera_id is None:
        if len(ids) == 1:
            camera_id = ids[0]
        else:
            camera_id, ok = QInputDialog.getItem(window, "Load camera calibration", "camera", ids, 0, False)
            if not ok:
                return False
    if camera_id not in ids:
        window.inform("Load camera calibration", f"There is no camera {camera_id!r} (cameras: {', '.join(ids)}).")
        return False
    loaded = open_and_load(window, load_intrinsics, path=path, caption=f"Calibration of {camera_id}",
                           file_filter="intrinsics (*.yaml *.yml)", error_title="Cannot load calibration",
                           status="calibration")
    if loaded is None:
        return False
    path, intrinsics = loaded
    c = ids.index(camera_id)
    if packet is not None and c < len(packet.images) and packet.images[c] is not None:
        h, w = packet.images[c].shape[:2]
        if (intrinsics.width, intrinsics.height) != (w, h):
            window.inform("Cannot load calibration", f"{Path(path).name} is for {intrinsics.width}x"
                                                     f"{intrinsics.height} images, {camera_id} gives {w}x{h}.")
            return False
    calibrations = list(spec.calibrations) or [None] * len(ids)
    calibrations[c] = str(path)
    start_sources(window, dataclasses.replace(spec, calibrations=tuple(calibrations)))
    window.show_message(f"{camera_id} calibrated from {Path(path).name}; tracking restarted")
    return True


def _n_cameras(spec):
    if spec.devices:
        return len(spec.devices)
    _, cams, _ = spec.open()
    return len(cams)
