"""A key's shot set in the project file (version 4): the file-shaped list and its hardened reader.

Each shot is an object: ``camera`` (id), the camera's intrinsics (``width``, ``height``, ``K``, ``dist``,
``calibrated``), ``points_px`` (M rows of [x, y], null for a missing marker) and ``source``: ``{"path": ...,
"frame": n}`` for a frame of a file, ``{"image_base64": ...}`` for a live camera's encoded image (PNG or JPEG, at
most :data:`puppetcam.shots.MAX_IMAGE_BYTES` once decoded), or null when the frame was not kept; ``moment``
(optional, a string) for shots a rig's cameras took at one instant. A version-4 reader that predates ``moment``
ignores it, which only solves such shots with free views again.
"""

from __future__ import annotations

import base64
import binascii

import numpy as np

from ..calibration.sanity import read_intrinsics
from ..shots.shotset import MAX_FRAME_INDEX, MAX_IMAGE_BYTES, MAX_PATH, MAX_POINT_PX, MAX_SHOTS, FrameSource, Shot, \
    ShotSet

MAX_IMAGE_CHARS = 4 * (MAX_IMAGE_BYTES // 3 + 1)


def shots_document(shot_set: ShotSet) -> list:
    out = []
    for s in shot_set:
        c = s.intrinsics
        src = None
        if s.source is not None:
            src = ({"image_base64": base64.b64encode(s.source.image).decode("ascii")} if s.source.live
                   else {"path": s.source.path, "frame": s.source.frame})
        out.append({"camera": s.camera_id, "width": c.width, "height": c.height, "K": c.K.tolist(),
                    "dist": c.dist.tolist(), "calibrated": bool(c.calibrated),
                    "points_px": [None if np.isnan(p[0]) else [float(p[0]), float(p[1])] for p in s.points_px],
                    "source": src, **({} if s.moment is None else {"moment": s.moment})})
    return out


def read_shots(r, doc, where, n_markers) -> ShotSet:
    """The ShotSet of the list ``doc``; FileFormatError (through the FieldReader ``r``) names the field."""
    shots = []
    for n, s in enumerate(r.list(doc, None, where, min_len=1, max_len=MAX_SHOTS)):
        w = f"{where}[{n}]"
        r.object(s, None, w)
        camera = r.string(s, "camera", w, nonempty=True, max_len=200)
        intr = read_intrinsics(r, s, w)
        pts = r.array(s, "points_px", w, shape=(n_markers, 2), nullable=True, lo=-MAX_POINT_PX, hi=MAX_POINT_PX)
        src_doc = r.object(s, "source", w, default=None)
        source = None
        if src_doc is not None:
            sw = f"{w}.source"
            if "image_base64" in src_doc:
                text = r.string(src_doc, "image_base64", sw, max_len=MAX_IMAGE_CHARS)
                try:
                    image = base64.b64decode(text.encode("ascii"), validate=True)
                except (binascii.Error, UnicodeEncodeError, ValueError):
                    raise r.fail(f"{sw}.image_base64", "is not valid base64") from None
                with r.checking(sw):
                    source = FrameSource(image=image)
            else:
                path = r.string(src_doc, "path", sw, nonempty=True, max_len=MAX_PATH)
                frame = r.integer(src_doc, "frame", sw, default=0, lo=0, hi=MAX_FRAME_INDEX)
                with r.checking(sw):
                    source = FrameSource(path, frame)
        moment = r.string(s, "moment", w, default=None, nonempty=True, max_len=200)
        with r.checking(w):
            shots.append(Shot(pts, camera, intr, source, moment))
    with r.checking(where):
        return ShotSet(tuple(shots))
