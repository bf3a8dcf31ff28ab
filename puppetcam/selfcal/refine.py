"""Poses of a known puppet (marker offsets included) refined from a start: the frame-set step of the bundle
adjustment with the puppet and the cameras held fixed.

The pose solver gives the start (:func:`puppetcam.solve`); this refines it with the model the measurement uses
(``marker = origin + R_world @ offset``, the cameras' focal length, principal point and k1), so a measured puppet
can be compared with the true one and the template on the same footing.
"""

from __future__ import annotations

import numpy as np

from ..model.puppet import Puppet
from ..solve import solve
from .bundle import Bundle, BundleSettings
from .layout import joint_marker_offsets, make_layout
from .residuals import Kinematics, Shared
from .start import START_OPTIONS, initial_frames


def fixed_shared(puppet: Puppet, cameras, R_rig=None, t_rig=None):
    """The bundle's shared unknowns for a known puppet and cameras (the rig default: camera 0 alone)."""
    C = len(cameras)
    layout = make_layout(puppet, C)
    lengths = np.array([layout.template_length[j[0]] for j in layout.bone_joints])
    return layout, Shared(
        lengths=lengths, marker_offset=joint_marker_offsets(puppet)[list(layout.marker_joint)].copy(),
        focal=np.array([c.focal_px for c in cameras]), pp=np.array([[c.K[0, 2], c.K[1, 2]] for c in cameras]),
        k1=np.array([c.dist[0] if c.dist.size else 0.0 for c in cameras]),
        R_rig=np.tile(np.eye(3), (C, 1, 1)) if R_rig is None else np.array(R_rig, dtype=float),
        t_rig=np.zeros((C, 3)) if t_rig is None else np.array(t_rig, dtype=float))


def refine_poses(puppet: Puppet, points, cameras, *, R_rig=None, t_rig=None, huber_px=3.0):
    """Solve each frame (points (C, M, 2) per frame, a list) with the pose solver, then refine with the puppet's
    marker offsets and the cameras held fixed. With a rig (R_rig, t_rig: camera from rig) the frame's cameras are
    locked to it (its frame is camera 0's); without one, several cameras are first solved free and the rig taken from those solves
    (:func:`puppetcam.solve.rig_from_solves`). Returns per frame (R_local (N, 3, 3), R_root (3, 3), t_root (3,)): the
    pose and the root in the rig frame, or None where the solver found nothing."""
    from ..model.views import Rig
    from ..solve import rig_from_solves

    points = [np.asarray(p, dtype=float) for p in points]
    if R_rig is None and len(cameras) > 1:
        # no rig known: estimate it from free-view solves, the way a replay does on the way
        free = [solve(puppet, p, cameras, options=START_OPTIONS) for p in points]
        est = rig_from_solves(free)
        R_rig, t_rig = est.R_cam_from_rig, est.t_cam_from_rig
    layout, shared = fixed_shared(puppet, cameras, R_rig, t_rig)
    kin = Kinematics(layout)
    rig = Rig(shared.R_rig, shared.t_rig) if R_rig is not None and len(cameras) > 1 else None
    out = []
    for pts in points:
        pts = np.asarray(pts, dtype=float)
        res = solve(puppet, pts, cameras, rig=rig, options=START_OPTIONS)
        if res.pose is None:
            out.append(None)
            continue
        if rig is not None:
            root = res.root_in_rig
            views = [[root] + [None] * (len(cameras) - 1)]
            R0, t0 = np.eye(3)[None], np.zeros((1, 3))  # root_in_rig is already in the rig frame
            state = initial_frames(res.pose, views, R0, t0)
        else:
            views = [list(res.views)]
            state = initial_frames(res.pose, views, shared.R_rig, shared.t_rig)
        # one frame's pose is cheap to converge fully, and it is a key: no stop within the noise here
        bundle = Bundle(kin, [pts[None]], [(c.width, c.height) for c in cameras],
                        settings=BundleSettings(max_iterations=30, huber_px=huber_px, noise_tolerance=None))
        _, frames, _ = bundle.adjust(shared, [state], fix_shared=True)
        out.append((frames[0].R_local, frames[0].R_root[0], frames[0].t_root[0]))
    return out
