"""Estimating a locked rig from earlier free-view solves.

Every free-view solve gives each camera's pose relative to the figure; two cameras' poses relative to the
same figure give their pose relative to each other. Averaged over several frame-sets, that is the rig the
locked-rig mode then keeps fixed (6 unknowns per frame instead of 6 per camera).
"""

from __future__ import annotations

import numpy as np

from ..model.rotations import mean_rotation
from ..model.views import Rig
from .result import SolveResult


def rig_from_solves(results, *, reference=0) -> Rig:
    """The cameras' relative poses from successful free-view solves of the same cameras.

    results : sequence of :class:`SolveResult` with one view per camera each; failed ones are skipped
    reference : the camera whose frame becomes the rig frame
    Raises ValueError when no result qualifies or the camera counts differ.
    """
    usable = [r for r in results if isinstance(r, SolveResult) and r and all(v is not None for v in r.views)]
    if not usable:
        raise ValueError("rig_from_solves needs at least one successful multi-camera solve")
    C = len(usable[0].views)
    if any(len(r.views) != C for r in usable):
        raise ValueError("rig_from_solves: the solves do not all have the same number of cameras")
    if not 0 <= reference < C:
        raise ValueError(f"reference must be a camera index in [0, {C}), got {reference}")
    R = np.empty((C, 3, 3))
    t = np.empty((C, 3))
    for c in range(C):
        rel_R, rel_t = [], []
        for r in usable:
            Rc, tc = r.views[c].R_cam_from_root, r.views[c].t_cam_from_root
            R0, t0 = r.views[reference].R_cam_from_root, r.views[reference].t_cam_from_root
            # X_c = Rc (R0^T (X_0 - t0)) + tc
            rel_R.append(Rc @ R0.T)
            rel_t.append(tc - Rc @ R0.T @ t0)
        R[c] = mean_rotation(np.array(rel_R))
        t[c] = np.median(np.array(rel_t), axis=0)
    return Rig(R, t)
