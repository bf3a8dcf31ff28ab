"""Camera intrinsics in OpenCV's own FileStorage YAML, so OpenCV tools (``cv::FileStorage``) read our files and
we read theirs.

Fields written: ``format: "puppetcam.intrinsics"``, ``version: 1``, ``calibration_time``, ``camera_name``,
``image_width``, ``image_height``, ``camera_matrix`` (3x3), ``distortion_coefficients`` (1xN, OpenCV order
k1 k2 p1 p2 k3), ``rms`` (RMS reprojection error in pixels, -1 if unknown), ``calibrated`` (0 for the
no-calibration default guess), ``views`` and a ``board`` map describing the board used.

Files without a ``format`` field (written by OpenCV's calibration samples and other tools) are read too, as
long as they hold camera_matrix, distortion_coefficients, image_width and image_height.
"""

from __future__ import annotations

import datetime as _dt
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from .. import FileFormatError
from ..fileio import atomic_write_text
from ..model.camera import Intrinsics
from .board import BoardSpec

logger = logging.getLogger(__name__)

INTRINSICS_FORMAT = "puppetcam.intrinsics"
INTRINSICS_VERSION = 1


@dataclass(frozen=True)
class CalibrationFile:
    """What an intrinsics YAML holds. rms_px : NaN when the file does not say. board : None when absent."""

    intrinsics: Intrinsics
    rms_px: float = math.nan
    board: BoardSpec | None = None
    camera_name: str = ""
    calibration_time: str = ""
    views: int = 0


def intrinsics_yaml(intrinsics, *, rms_px=None, board=None, camera_name="", views=0, calibration_time=None):
    """The YAML text for ``intrinsics`` (see the module docstring for the fields)."""
    if not isinstance(intrinsics, Intrinsics):
        raise ValueError(f"intrinsics must be an Intrinsics, got {type(intrinsics).__name__}")
    if board is not None and not isinstance(board, BoardSpec):
        raise ValueError(f"board must be a BoardSpec or None, got {type(board).__name__}")
    stamp = calibration_time or _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    fs = cv2.FileStorage("intrinsics.yaml", cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY)
    fs.write("format", INTRINSICS_FORMAT)
    fs.write("version", INTRINSICS_VERSION)
    fs.write("calibration_time", stamp)
    fs.write("camera_name", str(camera_name))
    fs.write("image_width", int(intrinsics.width))
    fs.write("image_height", int(intrinsics.height))
    fs.write("camera_matrix", np.asarray(intrinsics.K, dtype=np.float64))
    dist = intrinsics.dist if intrinsics.dist.size else np.zeros(5)
    fs.write("distortion_coefficients", np.asarray(dist, dtype=np.float64).reshape(1, -1))
    fs.write("rms", float(rms_px) if rms_px is not None and math.isfinite(rms_px) else -1.0)
    fs.write("calibrated", int(bool(intrinsics.calibrated)))
    fs.write("views", int(views))
    if board is not None:
        fs.startWriteStruct("board", cv2.FileNode_MAP)
        for key, value in board.to_dict().items():
            fs.write(key, int(value) if isinstance(value, bool) else value)
        fs.endWriteStruct()
    return fs.releaseAndGetString()


def save_intrinsics(path, intrinsics, *, rms_px=None, board=None, camera_name="", views=0):
    """Write the intrinsics YAML atomically (the folder is created if needed)."""
    path = Path(path)
    if path.suffix.lower() not in (".yaml", ".yml"):
        raise ValueError(f"{path}: an intrinsics file must end in .yaml or .yml (OpenCV picks the format by name)")
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, intrinsics_yaml(intrinsics, rms_px=rms_px, board=board, camera_name=camera_name,
                                            views=views))


def save_calibration_result(path, result, *, camera_name=""):
    """Write a :class:`~puppetcam.calibration.intrinsics.CalibrationResult`."""
    save_intrinsics(path, result.intrinsics, rms_px=result.rms_px, board=result.board, camera_name=camera_name,
                    views=len(result.frame_indices))


def _number(path, fs, key, *, required=True, integer=False):
    node = fs.getNode(key)
    if node.isNone() or node.empty():
        if required:
            raise FileFormatError(path, key, "missing")
        return None
    if not (node.isInt() or node.isReal()):
        raise FileFormatError(path, key, "expected a number")
    value = node.real()
    if integer and (not node.isInt() or value != int(value)):
        raise FileFormatError(path, key, f"expected an integer, got {value}")
    return int(value) if integer else float(value)


def _matrix(path, fs, key):
    node = fs.getNode(key)
    if node.isNone() or node.empty():
        raise FileFormatError(path, key, "missing")
    try:
        mat = node.mat()
    except cv2.error:
        mat = None
    if mat is None:
        raise FileFormatError(path, key, "expected an !!opencv-matrix")
    return np.asarray(mat, dtype=float)


def load_calibration(path):
    """Read an intrinsics YAML (ours or OpenCV's) into a :class:`CalibrationFile`; FileFormatError names the
    file and the field that is wrong."""
    path = Path(path)
    if not path.is_file():
        raise FileFormatError(path, "", "no such file")
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:  # the binding reports some parse errors as SystemError
        cause = exc.__cause__ if isinstance(exc, SystemError) and exc.__cause__ is not None else exc
        # OpenCV puts "<file>(<line>): <what>" of a parse error in the 'func' field
        where = str(getattr(cause, "func", "") or "")
        detail = where.rpartition("): ")[2] if "): " in where else (getattr(cause, "err", "") or str(cause))
        line = where.rpartition("(")[2].partition(")")[0] if "): " in where else ""
        raise FileFormatError(path, f"line {line}" if line.isdigit() else "",
                              f"not an OpenCV YAML/XML/JSON file ({detail.strip()})") from None
    if not fs.isOpened():
        raise FileFormatError(path, "", "cannot be read as an OpenCV FileStorage file")
    try:
        fmt = fs.getNode("format")
        if not fmt.isNone():
            if fmt.string() != INTRINSICS_FORMAT:
                raise FileFormatError(path, "format", f"expected {INTRINSICS_FORMAT!r}, got {fmt.string()!r}")
            version = _number(path, fs, "version", integer=True)
            if version != INTRINSICS_VERSION:
                raise FileFormatError(path, "version", f"unsupported version {version} (this puppetcam reads "
                                                       f"version {INTRINSICS_VERSION})")
        else:
            logger.info("%s: no 'format' field; reading it as a plain OpenCV calibration file", path)
        K = _matrix(path, fs, "camera_matrix")
        dist = _matrix(path, fs, "distortion_coefficients").ravel()
        width = _number(path, fs, "image_width", integer=True)
        height = _number(path, fs, "image_height", integer=True)
        calibrated = _number(path, fs, "calibrated", required=False, integer=True)
        try:
            intrinsics = Intrinsics(K, dist, width, height, calibrated=True if calibrated is None else bool(calibrated))
        except ValueError as exc:
            raise FileFormatError(path, "camera_matrix", str(exc)) from None
        rms = _number(path, fs, "rms", required=False)
        if rms is None:
            rms = _number(path, fs, "avg_reprojection_error", required=False)  # OpenCV's sample writes this
        board = None
        node = fs.getNode("board")
        if not node.isNone():
            if not node.isMap():
                raise FileFormatError(path, "board", "expected a map")
            fields = {}
            for key in node.keys():
                sub = node.getNode(key)
                fields[key] = sub.string() if sub.isString() else (int(sub.real()) if sub.isInt() else sub.real())
            if "legacy" in fields:
                fields["legacy"] = bool(fields["legacy"])
            board = BoardSpec.from_dict(fields, path=f"{path}: board")
        views = _number(path, fs, "views", required=False, integer=True) or 0
        name = fs.getNode("camera_name")
        when = fs.getNode("calibration_time")
        return CalibrationFile(
            intrinsics=intrinsics, rms_px=rms if rms is not None and rms >= 0 else math.nan, board=board,
            camera_name=name.string() if name.isString() else "",
            calibration_time=when.string() if when.isString() else "", views=views,
        )
    finally:
        fs.release()


def load_intrinsics(path):
    """Just the :class:`~puppetcam.model.camera.Intrinsics` of an intrinsics YAML."""
    return load_calibration(path).intrinsics
