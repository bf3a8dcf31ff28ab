"""A cold start that needs no user: views from the rigid torso, limbs from triangulated markers.

1. The torso (every marker fixed to the root) is rigid, so each camera's view follows from its torso
   markers by PnP. The torso is nearly flat, so both mirror candidates of the planar solution are kept.
2. For each combination of candidates the cameras' relative poses are known; the limb markers are
   triangulated in the root frame and the combination whose triangulation reprojects best wins.
3. Limb angles follow analytically from the triangulated points (:func:`pose_from_points`).
"""

from __future__ import annotations

import itertools
import math

import cv2
import numpy as np

from ..model.kinematics import Skeleton, rest_pose
from ..model.rotations import axis_angle_matrix, cross, log_so3, rotation_between

MIN_PNP_POINTS = 4
_EYE = np.eye(3)


def _rodrigues(rvec):
    return cv2.Rodrigues(np.asarray(rvec, dtype=float).reshape(3))[0]


def view_candidates(model_pts, uv):
    """Camera-from-root poses that project the rigid ``model_pts`` (K, 3) onto normalised ``uv`` (K, 2).

    Returns a list of (R (3, 3), t (3,), rms) sorted by rms, at most three, mirror twins included.
    """
    obj = np.ascontiguousarray(model_pts, dtype=np.float64)
    img = np.ascontiguousarray(uv, dtype=np.float64)
    out = []
    ok, rvecs, tvecs, _ = cv2.solvePnPGeneric(obj, img, _EYE, None, flags=cv2.SOLVEPNP_SQPNP)
    if ok:
        out += [(_rodrigues(r), np.asarray(t, float).reshape(3)) for r, t in zip(rvecs, tvecs)]
    # the two solutions of the best-fitting plane: the near-flat torso's mirror ambiguity
    centroid = obj.mean(axis=0)
    _, _, Vt = np.linalg.svd(obj - centroid)
    F = Vt.T.copy()
    if np.linalg.det(F) < 0:
        F[:, 2] = -F[:, 2]
    planar = (obj - centroid) @ F
    planar[:, 2] = 0.0
    ok, rvecs, tvecs, _ = cv2.solvePnPGeneric(planar, img, _EYE, None, flags=cv2.SOLVEPNP_IPPE)
    if ok:
        for r, t in zip(rvecs, tvecs):
            R = _rodrigues(r) @ F.T
            out.append((R, np.asarray(t, float).reshape(3) - R @ centroid))
    scored = []
    for R, t in out:
        X = obj @ R.T + t
        if np.any(X[:, 2] <= 0):
            continue
        rms = float(np.sqrt(np.mean(np.sum((X[:, :2] / X[:, 2:3] - img) ** 2, axis=1))))
        if all(np.linalg.norm(log_so3(R @ R2.T)) > math.radians(5.0) for R2, _, _ in scored):
            scored.append((R, t, rms))
    scored.sort(key=lambda c: c[2])
    return scored[:3]


def triangulate(uv, observed, R, t):
    """Linear (DLT) triangulation in the root frame.

    uv : (C, M, 2) normalised points; observed : (C, M) bool; R, t : (C, 3, 3), (C, 3) camera-from-root.
    Returns (points (M, 3) NaN where seen by fewer than two cameras, rms (M,) reprojection error in
    normalised units, NaN likewise).
    """
    C, M = observed.shape
    P = np.concatenate([R, t[:, :, None]], axis=2)  # (C, 3, 4)
    rows = np.zeros((M, 2 * C, 4))
    rows[:, 0::2] = uv[:, :, 0].T[:, :, None] * P[None, :, 2] - P[None, :, 0]
    rows[:, 1::2] = uv[:, :, 1].T[:, :, None] * P[None, :, 2] - P[None, :, 1]
    mask = np.repeat(observed.T, 2, axis=1)
    rows = np.where(mask[:, :, None], np.nan_to_num(rows), 0.0)
    good = observed.sum(axis=0) >= 2
    points = np.full((M, 3), np.nan)
    rms = np.full(M, np.nan)
    if good.any():
        _, _, Vt = np.linalg.svd(rows[good])
        h = Vt[:, -1]
        with np.errstate(divide="ignore", invalid="ignore"):
            pts = h[:, :3] / h[:, 3:4]
        points[good] = pts
        X = np.einsum("cij,mj->cmi", R, pts) + t[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            err = np.sum((X[..., :2] / X[..., 2:3] - uv[:, good]) ** 2, axis=-1)
        obs = observed[:, good]
        err = np.where(obs & (X[..., 2] > 0), err, np.where(obs, 1e6, 0.0))
        rms[good] = np.sqrt(err.sum(axis=0) / obs.sum(axis=0))
    return points, rms


def _align_two(u1, u2, v1, v2):
    """Rotation taking u1 exactly onto v1 and u2 as near as possible onto v2 (all unit 3-vectors)."""
    def frame(a, b):
        b = b - (b @ a) * a
        b = b / np.linalg.norm(b)
        return np.stack([a, b, cross(a, b)], axis=1)
    return frame(v1, v2) @ frame(u1, u2).T


def _signed_angle(axis, a, b):
    """Angle of the rotation about ``axis`` taking the projection of ``a`` onto that of ``b``."""
    a = a - (a @ axis) * axis
    b = b - (b @ axis) * axis
    return math.atan2(axis @ cross(a, b), a @ b)


def pose_from_points(skel: Skeleton, points, *, min_bend=math.radians(8.0)):
    """Analytic internal pose from marker positions in the root frame, joints in tree order.

    points : (M, 3), NaN where unknown. A ball joint turns its bone onto the observed direction of its child
    marker; when that child is a hinge with a marker beyond it, the ball's twist puts the hinge axis
    perpendicular to the limb's plane (Kabsch on two vectors). A hinge bends its bone onto its child.
    Joints whose child markers are unknown stay at rest. Returns (R_local (N, 3, 3), hinge (N,)).
    """
    puppet = skel.puppet
    pose = rest_pose(puppet)
    R_local = np.array(pose.R_local)
    hinge = np.zeros(len(puppet.joints))
    target = np.full((len(puppet.joints), 3), np.nan)
    target[skel.marker_joints] = points
    known = np.all(np.isfinite(target), axis=1)
    children = [puppet.children(i) for i in range(len(puppet.joints))]
    R_world = np.empty((len(puppet.joints), 3, 3))
    origin = np.empty((len(puppet.joints), 3))
    R_world[0], origin[0] = _EYE, 0.0
    for i, j in enumerate(puppet.joints):
        if i > 0:
            p = j.parent
            origin[i] = origin[p] + R_world[p] @ j.offset_m
            R_rest = R_world[p]  # this joint's frame before its own rotation
        else:
            R_rest = _EYE
        if j.dof == "ball":
            seen = [c for c in children[i] if known[c] and np.linalg.norm(puppet.joints[c].offset_m) > 1e-9]
            if len(seen) >= 2:
                A = np.array([puppet.joints[c].offset_m for c in seen])
                B = (target[seen] - origin[i]) @ R_rest  # into the rest frame
                U, _, Vt = np.linalg.svd(B.T @ A)
                S = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
                R_local[i] = U @ S @ Vt
            elif len(seen) == 1:
                c = seen[0]
                jc = puppet.joints[c]
                r1 = jc.offset_m / np.linalg.norm(jc.offset_m)
                d1 = R_rest.T @ (target[c] - origin[i])
                d1 /= max(np.linalg.norm(d1), 1e-12)
                R = rotation_between(r1, d1)
                grand = [g for g in children[c] if known[g]]
                if jc.dof == "hinge" and grand:
                    d2 = R_rest.T @ (target[grand[0]] - target[c])
                    n = cross(d1, d2 / max(np.linalg.norm(d2), 1e-12))
                    if np.linalg.norm(n) > math.sin(min_bend):
                        # twist so that the hinge axis lies along the limb plane's normal
                        R = _align_two(r1, jc.axis, d1, n / np.linalg.norm(n))
                R_local[i] = R
        elif j.dof == "hinge":
            seen = [c for c in children[i] if known[c]]
            if seen:
                c = seen[0]
                r = puppet.joints[c].offset_m
                d = R_rest.T @ (target[c] - origin[i])
                hinge[i] = _signed_angle(j.axis, r, d)
                R_local[i] = axis_angle_matrix(j.axis, hinge[i])
        R_world[i] = R_rest @ R_local[i] if i > 0 else R_local[i]
    return R_local, hinge


def _reprojection_rms(points, uv, observed, R, t):
    """RMS over observed entries of projecting known points (M, 3) through cameras R, t (normalised units)."""
    X = np.einsum("cij,mj->cmi", R, points) + t[:, None]
    if np.any(X[..., 2][observed] <= 0):
        return math.inf
    err = np.sum((X[..., :2] / X[..., 2:3] - uv) ** 2, axis=-1)[observed]
    return float(np.sqrt(err.mean())) if err.size else 0.0


def torso_hypotheses(skel: Skeleton, uv, observed, rigid_rows, model_rigid, *, R_cam_from_rig=None,
                     t_cam_from_rig=None, locked=False, max_combos=27):
    """Ranked camera-from-root transforms for all cameras at once.

    In free-view mode each camera's PnP candidates are combined; in locked-rig mode every candidate of every
    camera is carried through the rig to all cameras. Returns a list of (score, R (C, 3, 3), t (C, 3)) sorted
    by score (torso reprojection plus limb triangulation error, normalised units); empty when a camera (free
    views) or every camera (locked rig) sees fewer than MIN_PNP_POINTS torso markers.
    """
    C, M = observed.shape
    rigid_rows = list(rigid_rows)
    per_cam = []
    for c in range(C):
        rows = [m for m in rigid_rows if observed[c, m]]
        if len(rows) < MIN_PNP_POINTS:
            per_cam.append([])
            continue
        idx = [rigid_rows.index(m) for m in rows]
        per_cam.append(view_candidates(model_rigid[idx], uv[c, rows]))
    if locked:
        Rc0, tc0 = R_cam_from_rig, t_cam_from_rig
        transforms = []
        for c, cands in enumerate(per_cam):
            for R, t, _ in cands:
                R_rr = Rc0[c].T @ R
                t_rr = Rc0[c].T @ (t - tc0[c])
                transforms.append((Rc0 @ R_rr, np.einsum("cij,j->ci", Rc0, t_rr) + tc0))
    else:
        if any(not cands for cands in per_cam):
            return []
        transforms = [(np.stack([c[0] for c in combo]), np.stack([c[1] for c in combo]))
                      for combo in itertools.islice(itertools.product(*per_cam), max_combos)]
    limb_rows = np.setdiff1d(np.arange(M), rigid_rows)
    obs_rigid = observed[:, rigid_rows]
    combos = []
    for R, t in transforms:
        score = _reprojection_rms(model_rigid, uv[:, rigid_rows], obs_rigid, R, t)
        if C >= 2 and limb_rows.size and np.isfinite(score):
            _, rms = triangulate(uv[:, limb_rows], observed[:, limb_rows], R, t)
            if np.any(np.isfinite(rms)):
                score += float(np.nanmean(rms))
        combos.append((score, R, t))
    combos.sort(key=lambda c: c[0])
    return [c for c in combos if np.isfinite(c[0])]


def neutral_views(uv, observed, model_points):
    """The paper's plain start for each camera: the figure at rest facing the camera, centred on its markers.

    uv : (C, M, 2) normalised; observed : (C, M); model_points : (M, 3) rest-pose markers in the root frame.
    Depth comes from the ratio of the rest figure's extent to the markers' extent in the image.
    Returns R (C, 3, 3), t (C, 3).
    """
    C = uv.shape[0]
    R_facing = np.diag([1.0, -1.0, -1.0])  # figure's left to image right, up to image up, facing the camera
    extent = np.linalg.norm(model_points.max(axis=0) - model_points.min(axis=0))
    centre = model_points.mean(axis=0)
    R = np.tile(R_facing, (C, 1, 1))
    t = np.zeros((C, 3))
    for c in range(C):
        pts = uv[c, observed[c]]
        size = np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)) if len(pts) >= 2 else 0.0
        depth = extent / size if size > 1e-9 else 10.0 * extent
        mid = pts.mean(axis=0) if len(pts) else np.zeros(2)
        t[c] = depth * np.r_[mid, 1.0] - R_facing @ centre
    return R, t
