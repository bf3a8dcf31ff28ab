"""Camera intrinsics in OpenCV's own FileStorage YAML, so OpenCV tools (``cv::FileStorage``) read our files and
we read theirs.

Fields written: ``format: "puppetcam.intrinsics"``, ``version: 1``, ``calibration_time``, ``camera_name``,
``image_width``, ``image_height``, ``camera_matrix`` (3x3), ``distortion_coefficients`` (1xN, OpenCV order
k1 k2 p1 p2 k3), ``rms`` (RMS reprojection error in pixels, -1 if unknown), ``calibrated`` (0 for the
no-calibration default guess), ``views`` and a ``board`` map describing the board used.

Files without a ``format`` field (written by OpenCV's calibration samples and other tools) are read too, as
long as they hold camera_matrix, distortion_coefficients, image_width and image_height; their other fields are
ignored. Files are written by ``cv2.FileStorage`` and read by the pure-Python :mod:`.cvyaml` (OpenCV's parser
can corrupt memory on a malformed file); OpenCV's XML and JSON storage formats are not read.
"""

from __future__ import annotations

import datetime as _dt
import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from .. import FileFormatError
from ..fields import FieldReader, describe
from ..fileio import atomic_write_text, read_text
from ..model.camera import Intrinsics
from . import cvyaml
from .board import BoardSpec
from .sanity import MAX_IMAGE_SIDE, check_intrinsics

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


def _matrix(r, doc, key):
    value = r.value(doc, key)
    if not isinstance(value, cvyaml.Matrix):
        raise r.fail(key, f"expected an !!opencv-matrix, got {describe(value)}")
    if value.channels != 1:
        raise r.fail(key, f"must have one channel, got dt {value.channels}{value.dt}")
    return value.data.astype(float)


def _board(r, doc):
    fields = r.object(doc, "board", default=None)
    if fields is None:
        return None
    fields = dict(fields)
    if "legacy" in fields:  # FileStorage has no booleans: written as 0 or 1
        fields["legacy"] = bool(r.integer(fields, "legacy", "board", lo=0, hi=1))
    return BoardSpec.from_dict(fields, path=r.path, where="board")


def calibration_from_text(text, path="<text>"):
    """A :class:`CalibrationFile` from the text of an intrinsics YAML (see :func:`load_calibration`)."""
    doc = cvyaml.parse(text, path)
    r = FieldReader(path)
    if "format" in doc:
        r.header(doc, INTRINSICS_FORMAT, INTRINSICS_VERSION)
    else:
        logger.info("%s: no 'format' field; reading it as a plain OpenCV calibration file", path)
    K = _matrix(r, doc, "camera_matrix")
    dist = _matrix(r, doc, "distortion_coefficients")
    if dist.ndim != 2 or min(dist.shape) > 1:
        raise r.fail("distortion_coefficients", f"must be a 1xN or Nx1 matrix, got {dist.shape[0]}x{dist.shape[1]}")
    width = r.integer(doc, "image_width", lo=1, hi=MAX_IMAGE_SIDE)
    height = r.integer(doc, "image_height", lo=1, hi=MAX_IMAGE_SIDE)
    calibrated = r.integer(doc, "calibrated", lo=0, hi=1, default=1)
    intrinsics = check_intrinsics(r, K, dist, width, height, calibrated=bool(calibrated), K_name="camera_matrix",
                                  dist_name="distortion_coefficients")
    rms = r.number(doc, "rms", default=None)
    if rms is None:
        rms = r.number(doc, "avg_reprojection_error", default=None)  # OpenCV's calibration sample writes this
    return CalibrationFile(
        intrinsics=intrinsics, rms_px=rms if rms is not None and rms >= 0 else math.nan, board=_board(r, doc),
        camera_name=r.string(doc, "camera_name", default=""),
        calibration_time=r.string(doc, "calibration_time", default=""),
        views=r.integer(doc, "views", lo=0, default=0),
    )


def load_calibration(path: str | os.PathLike) -> CalibrationFile:
    """Read a camera's intrinsics YAML (ours, as ``puppetcam calibrate`` writes it, or OpenCV's FileStorage).

    The file is parsed by :mod:`.cvyaml`, never by ``cv2.FileStorage`` (whose parser a malformed file can make
    corrupt memory), and every number is checked (:mod:`.sanity`).

    Parameters
    ----------
    path : str or os.PathLike
        The YAML file (``camera_matrix``, ``distortion_coefficients``, ``image_width``, ``image_height``).

    Returns
    -------
    CalibrationFile
        ``intrinsics`` (an Intrinsics), and what the file says of the calibration: ``rms_px``, ``board``,
        ``camera_name``, ``views``.

    Raises
    ------
    puppetcam.FileFormatError
        The file is missing or malformed; the message names the file and the field (or line).

    Examples
    --------
    >>> import puppetcam
    >>> calib = puppetcam.load_calibration(puppetcam.data.sample_session("keyframes") / "cam0.calib.yaml")
    >>> calib.camera_name, calib.intrinsics.width, calib.intrinsics.height, float(calib.intrinsics.K[0, 0])
    ('synthetic cam0', 640, 480, 600.0)
    """
    path = Path(path)
    if not os.path.lexists(path):
        raise FileFormatError(path, "", "no such file")  # (the words the app's messages have always used)
    text = read_text(path, what="calibration file", max_bytes=cvyaml.MAX_BYTES)
    return calibration_from_text(text, path)


def load_intrinsics(path):
    """Just the :class:`~puppetcam.model.camera.Intrinsics` of an intrinsics YAML."""
    return load_calibration(path).intrinsics
