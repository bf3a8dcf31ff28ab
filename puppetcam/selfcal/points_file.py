"""Frame-sets given directly: a JSON file of marker pixels per held pose, shot and camera.

::

    {"format": "puppetcam.selfcal-points", "version": 1,
     "markers": ["pelvis", "chest", ...],                      # the rows, the template's marker names
     "cameras": [{"id": "cam0", "image_width": 640, "image_height": 480}, ...],
     "frame_sets": [ [ [ [[u, v] or null per marker] per camera ] per shot ] per held pose ]}
"""

from __future__ import annotations

import numpy as np

from ..fields import FieldReader
from ..fileio import atomic_write_json, read_json
from ..model.camera import default_intrinsics
from ..model.puppet import Puppet

FORMAT = "puppetcam.selfcal-points"
VERSION = 1
MAX_BYTES = 64 * 2**20
MAX_PIXEL = 1e6


def save_points(path, template: Puppet, frame_sets, cameras, camera_ids):
    """Write frame-sets ((S, C, M, 2) each, NaN unseen) and the cameras' image sizes."""
    doc = {"format": FORMAT, "version": VERSION, "markers": list(template.marker_names),
           "cameras": [{"id": cid, "image_width": c.width, "image_height": c.height}
                       for cid, c in zip(camera_ids, cameras)],
           "frame_sets": [np.where(np.isfinite(np.asarray(f)), np.asarray(f), None).tolist() for f in frame_sets]}
    atomic_write_json(path, doc)


def load_points(path, template: Puppet):
    """(frame-sets, cameras (the 60 degree guess at each size), camera ids); FileFormatError names the field."""
    r = FieldReader(path)
    doc = read_json(path, what="selfcal points file", max_bytes=MAX_BYTES)
    r.header(doc, FORMAT, VERSION)
    markers = r.list(doc, "markers", min_len=1, max_len=1000)
    if list(markers) != list(template.marker_names):
        raise r.fail("markers", f"must be the template's markers {', '.join(template.marker_names)}, got "
                                f"{', '.join(map(str, markers))}")
    cams, ids = [], []
    for i, c in enumerate(r.list(doc, "cameras", min_len=1, max_len=64)):
        where = f"cameras[{i}]"
        r.object(c, None, where)
        ids.append(r.string(c, "id", where, nonempty=True, max_len=200))
        cams.append(default_intrinsics(r.integer(c, "image_width", where, lo=1, hi=100_000),
                                       r.integer(c, "image_height", where, lo=1, hi=100_000)))
    sets = []
    M = len(markers)
    for k, f in enumerate(r.list(doc, "frame_sets", min_len=0, max_len=10_000)):
        where = f"frame_sets[{k}]"
        if not isinstance(f, list) or not f:
            raise r.fail(where, "must be a non-empty list of shots")
        arr = r.array({"v": f}, "v", where, shape=(len(f), len(cams), M, 2), nullable=True, lo=-MAX_PIXEL,
                      hi=MAX_PIXEL)
        sets.append(arr)
    return sets, tuple(cams), tuple(ids)
