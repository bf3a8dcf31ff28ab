"""The bundle adjustment's starting point: every frame-set solved alone with the template puppet and the starting
intrinsics (the existing pose solver), the rig from the multi-camera solves, each shot's root placed in the rig.
"""

from __future__ import annotations

import logging

import numpy as np

from ..model.camera import Intrinsics
from ..model.puppet import Puppet
from ..model.rotations import mean_rotation
from ..solve import SolverOptions, solve
from .bundle import new_frame_state

log = logging.getLogger(__name__)
MIN_MARKERS = 4  # a camera sees this many markers of a shot before its view is solved
# the template is not the puppet and the intrinsics are a guess: a start may miss by many pixels
START_OPTIONS = SolverOptions(max_rms_px=1000.0)


def _seen(points):
    return np.isfinite(points).all(axis=-1)


def solve_pose_set(template: Puppet, points, cameras):
    """Solve one frame-set alone. points (S, C, M, 2). Returns (pose, views) with views[s][c] a View or None,
    or None when no shot could be solved."""
    S, C = points.shape[:2]
    seen = _seen(points).sum(axis=-1) >= MIN_MARKERS  # (S, C)
    views = [[None] * C for _ in range(S)]
    pose, best = None, np.inf
    single = [s for s in range(S) if seen[s].sum() == 1]
    for s in range(S):
        cams = [c for c in range(C) if seen[s, c]]
        if len(cams) < 2:
            continue
        res = solve(template, points[s, cams], [cameras[c] for c in cams], options=START_OPTIONS)
        if not res:
            continue
        for c, v in zip(cams, res.views):
            views[s][c] = v
        if res.rms_px < best:
            pose, best = res.pose, res.rms_px
    if single:
        if len(single) >= 2 and pose is None:
            pose_s, vs = _solve_shots(template, points, cameras, single, seen)
            if pose_s is not None:
                pose = pose_s
                for s, (c, v) in vs.items():
                    views[s][c] = v
        else:
            for s in single:
                c = int(np.flatnonzero(seen[s])[0])
                start = (pose, [_view_for(template, pose, points[s, c], cameras[c])]) if pose is not None else None
                res = solve(template, points[s, c][None], [cameras[c]], start=start, options=START_OPTIONS)
                if res:
                    views[s][c] = res.views[0]
                    if pose is None:
                        pose = res.pose
    if pose is None:
        return None
    return pose, views


def _view_for(template, pose, pts, camera):
    """A view of ``pose`` in one camera from its points (the pose held fixed): PnP on the template's markers."""
    import cv2

    from ..model.kinematics import Skeleton
    from ..model.views import View

    P = Skeleton(template).marker_positions(pose.R_local)
    ok = np.isfinite(pts).all(axis=1)
    success, rvec, tvec = cv2.solvePnP(P[ok], pts[ok], camera.K, camera.dist, flags=cv2.SOLVEPNP_SQPNP)
    R, _ = cv2.Rodrigues(rvec)
    return View(R, tvec.ravel())


def _solve_shots(template, points, cameras, shots, seen):
    from ..shots import Shot, ShotSet, solve_shots
    from ..shots.shotset import FrameSource

    items, where = [], []
    for s in shots:
        c = int(np.flatnonzero(seen[s])[0])
        items.append(Shot(points_px=points[s, c], camera_id=f"cam{c}", intrinsics=cameras[c],
                          source=FrameSource(path="selfcal", frame=s)))
        where.append((s, c))
    out = solve_shots(template, ShotSet(tuple(items)), options=START_OPTIONS)
    if out.result.pose is None:
        return None, {}
    return out.result.pose, {s: (c, v) for (s, c), v in zip(where, out.result.views) if v is not None}


def initial_rig(all_views, n_cameras):
    """Cameras' poses relative to camera 0 from the shots both saw: (R (C, 3, 3), t (C, 3)); a camera never seen
    together with camera 0 is chained through the others (breadth first). Raises ValueError when one cannot be."""
    R = np.tile(np.eye(3), (n_cameras, 1, 1))
    t = np.zeros((n_cameras, 3))
    known = {0}
    while len(known) < n_cameras:
        added = False
        for c in range(n_cameras):
            if c in known:
                continue
            rel_R, rel_t = [], []
            for views in all_views:
                for shot in views:
                    for k in known:
                        if shot[c] is not None and shot[k] is not None:
                            Rc, tc = shot[c].R_cam_from_root, shot[c].t_cam_from_root
                            Rk, tk = shot[k].R_cam_from_root, shot[k].t_cam_from_root
                            # X_c = Rc Rk^T (X_k - tk) + tc and X_k = R[k] X_rig + t[k]
                            Rck = Rc @ Rk.T
                            rel_R.append(Rck @ R[k])
                            rel_t.append(Rck @ (t[k] - tk) + tc)
            if rel_R:
                R[c] = mean_rotation(np.array(rel_R))
                t[c] = np.median(np.array(rel_t), axis=0)
                known.add(c)
                added = True
        if not added:
            missing = sorted(set(range(n_cameras)) - known)
            raise ValueError(f"camera(s) {missing} never saw a pose together with the others: their place in the "
                             "rig is unknown; hold some poses where every camera sees the puppet")
    return R, t


def initial_frames(pose, views, R_rig, t_rig):
    """The FrameState of one frame-set: each shot's root from the first camera that solved it."""
    S = len(views)
    R_root, t_root = np.tile(np.eye(3), (S, 1, 1)), np.zeros((S, 3))
    for s, shot in enumerate(views):
        c = next((k for k, v in enumerate(shot) if v is not None), None)
        if c is None:
            continue  # unseen shot: its rows are all NaN and it gets no residuals
        v = shot[c]
        R_root[s] = R_rig[c].T @ v.R_cam_from_root
        t_root[s] = R_rig[c].T @ (v.t_cam_from_root - t_rig[c])
    return new_frame_state(len(pose.R_local), pose.R_local, pose.hinge_angle, R_root, t_root)


def check_cameras(cameras):
    for c, cam in enumerate(cameras):
        if not isinstance(cam, Intrinsics):
            raise ValueError(f"cameras[{c}] must be an Intrinsics, got {type(cam).__name__}")
