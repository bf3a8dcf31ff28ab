"""Frame-sets given directly: a JSON file of marker pixels per held pose, shot and camera.

::

    {"format": "puppetcam.selfcal-points", "version": 2,
     "markers": ["pelvis", "chest", ...],                      # the rows, the template's marker names
     "cameras": [{"id": "cam0", "image_width": 640, "image_height": 480}, ...],
     "frame_sets": [ [ [ [[u, v] or null per marker] per camera ] per shot ] per held pose ],
     "coverage": [ [ [ [c or null per marker] per camera ] per shot ] per held pose ]}   # optional

``coverage`` (version 2, optional; as a detection reports it) is the share of each seen marker's rim its
detection saw, in (0, 1], null where unseen or not known: it weighs partly covered markers by their measured
noise, as recordings and shot folders do. Version 1 (no ``coverage``) is still read.
"""

from __future__ import annotations

import numpy as np

from ..fields import FieldReader
from ..fileio import atomic_write_json, read_json
from ..model.camera import default_intrinsics
from ..model.puppet import Puppet

FORMAT = "puppetcam.selfcal-points"
VERSION = 2
READS = (1, 2)
MAX_BYTES = 64 * 2**20
MAX_PIXEL = 1e6


def _nulls(a):
    a = np.asarray(a, dtype=float)
    return np.where(np.isfinite(a), a, None).tolist()


def save_points(path, template: Puppet, frame_sets, cameras, camera_ids, coverage=None):
    """Write frame-sets ((S, C, M, 2) each, NaN unseen), the cameras' image sizes and, when given, each
    frame-set's rim coverage ((S, C, M) or None each, NaN unknown)."""
    doc = {"format": FORMAT, "version": VERSION, "markers": list(template.marker_names),
           "cameras": [{"id": cid, "image_width": c.width, "image_height": c.height}
                       for cid, c in zip(camera_ids, cameras)],
           "frame_sets": [_nulls(f) for f in frame_sets]}
    if coverage is not None:
        if len(coverage) != len(frame_sets):
            raise ValueError(f"coverage has {len(coverage)} entries for {len(frame_sets)} frame-sets")
        doc["coverage"] = [_nulls(np.full(np.shape(f)[:3], np.nan) if c is None else c)
                           for f, c in zip(frame_sets, coverage)]
    atomic_write_json(path, doc)


def load_points(path, template: Puppet):
    """(frame-sets, their coverage (None each where the file has none), cameras (the 60 degree guess at each
    size), camera ids); FileFormatError names the field."""
    r = FieldReader(path)
    doc = read_json(path, what="selfcal points file", max_bytes=MAX_BYTES)
    version = r.header(doc, FORMAT, READS)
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
        arr = r.array(f, None, where, shape=(len(f), len(cams), M, 2), nullable=True, lo=-MAX_PIXEL,
                      hi=MAX_PIXEL)
        sets.append(arr)
    coverage = [None] * len(sets)
    if version >= 2 and doc.get("coverage") is not None:
        covs = r.list(doc, "coverage", min_len=len(sets), max_len=len(sets))
        for k, (c, f) in enumerate(zip(covs, sets)):
            where = f"coverage[{k}]"
            cov = r.array(c, None, where, shape=f.shape[:3], nullable=True, lo=0.0, hi=1.0)
            if np.any(cov == 0):
                raise r.fail(where, "a seen marker's rim coverage must be above 0 (null where not seen)")
            coverage[k] = np.where(np.isfinite(f[..., 0]), cov, np.nan)  # unseen markers have no coverage
    return sets, coverage, tuple(cams), tuple(ids)
