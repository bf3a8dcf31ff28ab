"""The rig file: relative camera poses (and each camera's intrinsics) for the solver's locked-rig mode.

JSON, ``"format": "puppetcam.rig"``, ``"version": 1``::

    {
      "format": "puppetcam.rig", "version": 1, "units": "m", "reference": "cam0",
      "rms_px": 0.42, "sets": 35, "board": {...},
      "cameras": [
        {"id": "cam0", "R_cam_from_rig": [[1,0,0],[0,1,0],[0,0,1]], "t_cam_from_rig": [0,0,0],
         "image_width": 640, "image_height": 480, "K": [[...],[...],[...]], "dist": [k1, k2, p1, p2, k3],
         "rms_px": 0.40, "observations": 35},
        ...
      ]
    }

``X_cam = R_cam_from_rig @ X_rig + t_cam_from_rig``; the rig frame is the reference camera's frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..fields import FieldReader, describe
from ..fileio import atomic_write_json, read_json
from ..model.camera import Intrinsics
from ..model.views import Rig, checked_transform
from .board import BoardSpec
from .sanity import read_intrinsics

RIG_FORMAT = "puppetcam.rig"
RIG_VERSION = 1
MAX_FILE_BYTES = 4 * 2**20
MAX_CAMERAS = 64
MAX_DISTANCE_M = 1e4  # a camera 10 km from the reference is no rig


@dataclass(frozen=True)
class RigCamera:
    """R_cam_from_rig : (3, 3) rotation; t_cam_from_rig : (3,) metres; intrinsics : the camera's Intrinsics;
    rms_px : its reprojection error in the rig fit; observations : sets in which it saw the board."""

    camera_id: str
    R_cam_from_rig: np.ndarray
    t_cam_from_rig: np.ndarray
    intrinsics: Intrinsics
    rms_px: float = math.nan
    observations: int = 0

    def __post_init__(self):
        R, t = checked_transform(self.R_cam_from_rig, np.ravel(self.t_cam_from_rig),
                                 R_name=f"{self.camera_id}: R_cam_from_rig", t_name=f"{self.camera_id}: t_cam_from_rig")
        if not isinstance(self.intrinsics, Intrinsics):
            raise ValueError(f"{self.camera_id}: intrinsics must be an Intrinsics")
        object.__setattr__(self, "R_cam_from_rig", R)
        object.__setattr__(self, "t_cam_from_rig", t)

    @property
    def centre_in_rig(self):
        """ndarray, shape (3,): the camera centre in the rig frame."""
        return -self.R_cam_from_rig.T @ self.t_cam_from_rig


@dataclass(frozen=True)
class RigCalibration:
    """A calibrated camera rig as read from or written to a rig file: each camera's pose in the rig frame
    (the reference camera's frame) and its intrinsics. :meth:`solver_rig` gives the solver's locked-rig value."""

    reference: str
    cameras: tuple
    rms_px: float = math.nan
    sets: int = 0
    board: BoardSpec | None = None

    @property
    def camera_ids(self):
        return tuple(c.camera_id for c in self.cameras)

    def solver_rig(self, camera_ids=None):
        """The :class:`puppetcam.model.views.Rig` of the cameras ``camera_ids`` (default: all, in file order),
        in the order the solver will get their points."""
        cams = self.cameras if camera_ids is None else [self.camera(c) for c in camera_ids]
        return Rig(np.stack([c.R_cam_from_rig for c in cams]), np.stack([c.t_cam_from_rig for c in cams]))

    def camera(self, camera_id):
        for cam in self.cameras:
            if cam.camera_id == camera_id:
                return cam
        raise KeyError(f"no camera {camera_id!r} in the rig; cameras are {self.camera_ids}")


def _finite(x):
    return None if x is None or not math.isfinite(x) else float(x)


def rig_document(rig):
    return {
        "format": RIG_FORMAT, "version": RIG_VERSION, "units": "m", "reference": rig.reference,
        "rms_px": _finite(rig.rms_px), "sets": int(rig.sets),
        "board": rig.board.to_dict() if rig.board is not None else None,
        "cameras": [{
            "id": c.camera_id, "R_cam_from_rig": c.R_cam_from_rig.tolist(), "t_cam_from_rig": c.t_cam_from_rig.tolist(),
            "image_width": c.intrinsics.width, "image_height": c.intrinsics.height,
            "K": c.intrinsics.K.tolist(), "dist": c.intrinsics.dist.tolist(),
            "calibrated": bool(c.intrinsics.calibrated), "rms_px": _finite(c.rms_px),
            "observations": int(c.observations),
        } for c in rig.cameras],
    }


def save_rig(path, rig):
    """Write the rig JSON atomically (the folder is created if needed)."""
    if not isinstance(rig, RigCalibration):
        raise ValueError(f"rig must be a RigCalibration, got {type(rig).__name__}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_json(path, rig_document(rig))


def load_rig(path):
    """Read a rig JSON; FileFormatError names the file and the field."""
    path = Path(path)
    r = FieldReader(path)
    doc = read_json(path, what="rig file", max_bytes=MAX_FILE_BYTES)
    r.header(doc, RIG_FORMAT, RIG_VERSION)
    r.string(doc, "units", default="m", choices=("m",))
    cameras = []
    for i, c in enumerate(r.list(doc, "cameras", min_len=2, max_len=MAX_CAMERAS)):
        where = f"cameras[{i}]"
        r.object(c, None, where)
        cid = r.string(c, "id", where, nonempty=True, max_len=200)
        intr = read_intrinsics(r, c, where, width="image_width", height="image_height")
        R = r.rotation(c, "R_cam_from_rig", where)
        t = r.array(c, "t_cam_from_rig", where, shape=(3,), lo=-MAX_DISTANCE_M, hi=MAX_DISTANCE_M)
        with r.checking(where):
            cameras.append(RigCamera(camera_id=cid, R_cam_from_rig=R, t_cam_from_rig=t, intrinsics=intr,
                                     rms_px=r.number(c, "rms_px", where, lo=0, default=math.nan),
                                     observations=r.integer(c, "observations", where, lo=0, default=0)))
    ids = [c.camera_id for c in cameras]
    if len(set(ids)) != len(ids):
        raise r.fail("cameras", f"camera ids repeat: {', '.join(ids)}")
    reference = r.string(doc, "reference")
    if reference not in ids:
        raise r.fail("reference", f"{describe(reference)} is not one of the cameras {', '.join(ids)}")
    board = r.object(doc, "board", default=None)
    return RigCalibration(reference=reference, cameras=tuple(cameras),
                          rms_px=r.number(doc, "rms_px", lo=0, default=math.nan),
                          sets=r.integer(doc, "sets", lo=0, default=0),
                          board=None if board is None else BoardSpec.from_dict(board, path=path, where="board"))
