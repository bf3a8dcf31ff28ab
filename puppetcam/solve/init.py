"""A cold start that needs no user: views from the rigid torso, limbs from triangulated markers.

1. The torso (every marker fixed to the root) is rigid, so each camera's view follows from its torso
   markers by PnP (P3P's up to four solutions from three markers). The torso is nearly flat, so both mirror
   candidates of the planar solution are kept. With a locked rig, torso markers that several cameras see are
   triangulated in the rig frame and the torso fitted to them, so no camera needs to see three of them.
2. For each combination of candidates the cameras' relative poses are known; the limb markers are
   triangulated in the root frame and the combination whose triangulation reprojects best wins.
3. Limb angles follow analytically from the triangulated points (:func:`pose_from_points`).
"""

from __future__ import annotations

import itertools
import math

import cv2
import numpy as np

from ..model.kinematics import Skeleton
from ..model.rotations import compact_axis_angle_from_matrix, matrix_from_axis_angle, matrix_from_compact_axis_angle
from . import kernel_init
from .limits import violations

MIN_PNP_POINTS = 3  # P3P; four or more: SQPnP and its mirror twin
REACH_SAMPLES = 4  # hinge angles at which an off-centre marker's distance from its parent is tried
TWIST_STARTS = 4  # quarter turns of each ball about its bone tried by pose_from_points with offsets
TWIST_GATE = 0.003  # a limb whose markers fit within this share of the height needs no other twist
OFFSET_ITERATIONS = 5  # Gauss-Newton steps of pose_from_points for markers off their joints' centres
PRIOR_WEIGHT = 0.05  # radians of limit violation that one prior sigma from rest is worth
_EYE = np.eye(3)


def _rodrigues(rvec):
    return cv2.Rodrigues(np.asarray(rvec, dtype=float).reshape(3))[0]


def plane_normal(points):
    """Unit normal of the best-fitting plane of points (K, 3)."""
    return np.linalg.svd(points - points.mean(axis=0))[2][2]


def view_candidates(model_pts, uv, *, normal=None):
    """Camera-from-root poses that project the rigid ``model_pts`` (K, 3) onto normalised ``uv`` (K, 2).

    The PnP solution (SQPnP, the global least-squares optimum) and its mirror twin: a near-flat torso seen from
    a few figure heights away looks the same tilted toward the camera or away from it. The twin reflects the
    pose in depth along the viewing ray and the figure in its own best-fitting plane, which leaves the image
    of a flat figure unchanged under weak perspective; the LM polish then corrects the approximation.
    ``normal``: the model's plane normal, when the caller has it already.
    Returns a list of (R (3, 3), t (3,), rms) sorted by rms.
    """
    obj = np.ascontiguousarray(model_pts, dtype=np.float64)
    img = np.ascontiguousarray(uv, dtype=np.float64)
    if len(obj) < MIN_PNP_POINTS or not (np.all(np.isfinite(obj)) and np.all(np.isfinite(img))) \
            or np.abs(img).max() > 1e3:  # beyond 1000 focal lengths: no camera sees it
        return []
    try:
        if len(obj) == 3:
            return _p3p(obj, img)
        ok, rvecs, tvecs, _ = cv2.solvePnPGeneric(obj, img, _EYE, None, flags=cv2.SOLVEPNP_SQPNP)
    except cv2.error:  # degenerate points (all in one pixel, say): no view from them
        return []
    if not ok or not len(rvecs):
        return []
    if normal is None:
        normal = plane_normal(obj)
    Rs, ts, rms = kernel_init.mirror_twin(obj, img, _rodrigues(rvecs[0]), np.asarray(tvecs[0], float).reshape(3),
                                          np.asarray(normal, dtype=float))
    return [(Rs[k], ts[k], float(rms[k])) for k in np.argsort(rms) if np.isfinite(rms[k])]


def _p3p(obj, img):
    """P3P's solutions for three points: list of (R, t, 0.0), in front of the camera (three points fit exactly,
    so only the other markers can rank them)."""
    n, rvecs, tvecs = cv2.solveP3P(obj.reshape(-1, 1, 3), img.reshape(-1, 1, 2), _EYE, None, flags=cv2.SOLVEPNP_P3P)
    out = []
    for rv, tv in zip(rvecs[:n] if n else (), tvecs[:n] if n else ()):
        R, t = _rodrigues(rv), np.asarray(tv, float).reshape(3)
        if np.all(np.isfinite(R)) and np.all(np.isfinite(t)) and np.all((obj @ R.T + t)[:, 2] > 0):
            out.append((R, t, 0.0))
    return out


def rig_torso_views(uv, observed, rigid_rows, model_rigid, R_cam_from_rig, t_cam_from_rig):
    """With a locked rig: the cameras' views from the torso markers triangulated in the rig frame (each seen by
    two cameras or more), the torso fitted to them (Kabsch). Returns (R (C, 3, 3), t (C, 3)), or None when
    fewer than three torso markers can be triangulated or they are nearly in line."""
    rows = list(rigid_rows)
    pts, _ = triangulate(uv[:, rows], observed[:, rows], R_cam_from_rig, t_cam_from_rig)
    ok = np.all(np.isfinite(pts), axis=1)
    if ok.sum() < 3:
        return None
    A, B = np.asarray(model_rigid, float)[ok], pts[ok]
    ca, cb = A.mean(axis=0), B.mean(axis=0)
    U, S, Vt = np.linalg.svd((A - ca).T @ (B - cb))
    if S[1] < 1e-6 * max(S[0], 1e-300):  # in line: the turn about that line is unknown
        return None
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R_rig = Vt.T @ D @ U.T
    t_rig = cb - R_rig @ ca
    R = np.einsum("cij,jk->cik", R_cam_from_rig, R_rig)
    t = np.einsum("cij,j->ci", R_cam_from_rig, t_rig) + t_cam_from_rig
    return R, t


def triangulate(uv, observed, R, t):
    """Least-squares intersection of the markers' rays in the root frame.

    uv : (C, M, 2) normalised points; observed : (C, M) bool; R, t : (..., C, 3, 3), (..., C, 3)
    camera-from-root, with optional leading batch axes (several hypotheses at once).
    Minimises each point's summed squared distance to its rays (a closed-form 3x3 solve per marker).
    Returns (points (..., M, 3), rms (..., M) reprojection error in normalised units), NaN for markers seen
    by fewer than two cameras or with near-parallel rays.
    """
    R = np.asarray(R, dtype=float)
    t = np.asarray(t, dtype=float)
    batch = R.shape[:-3]
    C = R.shape[-3]
    points, rms = kernel_init.triangulate(np.ascontiguousarray(uv, dtype=float), np.ascontiguousarray(observed),
                                          np.ascontiguousarray(R.reshape(-1, C, 3, 3)),
                                          np.ascontiguousarray(t.reshape(-1, C, 3)))
    return points.reshape(batch + points.shape[1:]), rms.reshape(batch + rms.shape[1:])


def pose_from_points(skel: Skeleton, points, *, min_bend=math.radians(8.0), exact=False):
    """Analytic internal pose from marker positions in the root frame, joints in tree order.

    points : (M, 3), NaN where unknown. A ball joint turns its bone onto the observed direction of its child
    marker; when that child is a hinge with a marker beyond it, the ball's twist puts the hinge axis
    perpendicular to the limb's plane (the hinge then only bends). A ball with two or more child markers is
    fitted by Kabsch. A hinge bends its bone onto its child. Joints whose child markers are unknown stay at
    rest. Markers off their joints' centres (a version 2 puppet): the analytic angles take them for the centres
    (off by about the offsets; the LM polish that follows corrects that); with ``exact`` a Gauss-Newton fit from
    there, each limb twisted by quarter turns, puts the model's markers onto the points. The solver's starts use
    the analytic angles: as starts the exact fit measured no better (two cameras, 30 random puppets: 28 solved
    against 30) and ten times slower. Returns (R_local (N, 3, 3), hinge (N,)).
    """
    n = len(skel.parent)
    target = np.full((n, 3), np.nan)
    target[skel.marker_joints] = points
    known = np.all(np.isfinite(target), axis=1)
    args = (skel.parent, skel.offset, skel.dof_code, skel.hinge_axis_all, skel.child_ptr, skel.child_idx)
    R_local, hinge = kernel_init.pose_from_points(*args, np.nan_to_num(target), known, math.sin(min_bend))
    if skel.has_marker_offsets and exact:
        # markers off their joints' centres: the analytic angles (which take the markers for the centres) are a
        # start; a few Gauss-Newton steps on the internal DOFs put the model's markers onto the points
        R_local, hinge = _fit_with_twists(skel, R_local, hinge, np.asarray(points, dtype=float))
    return R_local, hinge


def _limb_groups(skel):
    """Per limb hanging off the torso: (the joints whose angles it sets (its ball first), its marker rows)."""
    puppet = skel.puppet
    rigid = puppet.rigid_joints()
    top = {}
    for i, j in enumerate(puppet.joints):
        if not rigid[i]:
            top[i] = top.get(j.parent, i) if not rigid[j.parent] else i
    groups = {}
    for i, root in top.items():
        groups.setdefault(root, [puppet.joints[root].parent]).append(i)
    row_of = {int(j): m for m, j in enumerate(skel.marker_joints)}
    return [(joints, [row_of[i] for i in joints if i in row_of]) for joints in groups.values()]


def _fit_with_twists(skel, R_local, hinge, points):
    """:func:`fit_to_points` from the analytic start turned about each ball's bone by quarter turns (how a limb
    twists about itself is what the centres-only angles get wrong), each limb keeping its best start."""
    puppet = skel.puppet
    seen = np.all(np.isfinite(points), axis=1)
    groups = _limb_groups(skel)
    fits = []
    for k in range(TWIST_STARTS):
        if k == 1 and all(fits[0][2][rows].sum() < len(rows) * (TWIST_GATE * puppet.height_m) ** 2
                          for _, rows in groups):
            break  # every limb fits from the analytic start (to the depth options' own accuracy): no other twist
        R0 = np.array(R_local)
        if k:
            for i in skel.ball_joints:
                kids = puppet.children(i)
                if kids:
                    bone = max((puppet.joints[c].offset_m for c in kids), key=lambda o: float(np.linalg.norm(o)))
                    n = float(np.linalg.norm(bone))
                    if n > 1e-12:
                        R0[i] = R0[i] @ matrix_from_axis_angle(bone / n, 2.0 * math.pi * k / TWIST_STARTS)
        R_fit, h_fit = fit_to_points(skel, R0, hinge, points)
        err = np.where(seen, np.sum((skel.marker_positions(R_fit) - np.nan_to_num(points)) ** 2, axis=1), 0.0)
        fits.append((R_fit, h_fit, err))
    R_best, h_best = np.array(fits[0][0]), np.array(fits[0][1])
    for joints, rows in groups:
        k = int(np.argmin([f[2][rows].sum() for f in fits])) if rows else 0
        R_best[joints[1:]] = fits[k][0][joints[1:]]
        h_best[joints[1:]] = fits[k][1][joints[1:]]
        if puppet.joints[joints[0]].dof != "fixed":
            R_best[joints[0]] = fits[k][0][joints[0]]
    return R_best, h_best


def fit_to_points(skel: Skeleton, R_local, hinge, points, *, iterations=OFFSET_ITERATIONS):
    """Internal pose whose markers lie nearest ``points`` (M, 3) in the root frame (NaN rows ignored), from
    (R_local (N, 3, 3), hinge (N,)): damped Gauss-Newton on the DOF columns of the :class:`Skeleton`. A DOF no
    known point depends on stays where it is. Returns (R_local, hinge), new arrays."""
    R_local = np.array(R_local, dtype=float)
    hinge = np.array(hinge, dtype=float)
    seen = np.all(np.isfinite(points), axis=1)
    if not seen.any():
        return R_local, hinge
    target = points[seen]

    def cost_of(R):
        return float(np.sum((skel.marker_positions(R)[seen] - target) ** 2))

    cost = cost_of(R_local)
    mu = 1e-6
    for _ in range(iterations):
        R_world, origin = skel.forward(R_local)
        J = skel.marker_jacobian(R_world, origin)[seen]  # (m, D, 3)
        r = (target - skel.markers_from_frames(R_world, origin)[seen]).reshape(-1)
        A = np.transpose(J, (0, 2, 1)).reshape(-1, J.shape[1])  # (3m, D)
        H = A.T @ A
        g = A.T @ r
        scale = max(float(np.trace(H)) / max(len(g), 1), 1e-300)
        for _ in range(6):
            dx = np.linalg.solve(H + mu * scale * np.eye(len(g)), g)
            R_new, h_new = _step(skel, R_local, hinge, dx)
            new = cost_of(R_new)
            if new < cost:
                R_local, hinge, cost, mu = R_new, h_new, new, max(mu * 0.3, 1e-9)
                break
            mu *= 10.0
        else:
            break
        if cost < (1e-7 * skel.puppet.height_m) ** 2:
            break
    return R_local, hinge


def _step(skel, R_local, hinge, dx):
    """The pose moved by dx along the Skeleton's DOF columns (ball: on the right, hinge: its angle)."""
    R_local = R_local.copy()
    hinge = hinge.copy()
    for i, d in zip(skel.ball_joints, skel.ball_cols):
        R_local[i] = R_local[i] @ matrix_from_compact_axis_angle(dx[d:d + 3])
    for i, d, a in zip(skel.hinge_joints, skel.hinge_cols, skel.hinge_axes):
        hinge[i] += dx[d]
        R_local[i] = matrix_from_axis_angle(a, hinge[i])
    return R_local, hinge


def limb_reach(skel, R_local=None):
    """Per joint below the torso, the distance from its parent's point to its own (in the pose ``R_local``,
    default rest), where a joint's point is its marker's centre when it carries a marker and its centre is not
    fixed to the torso, else the joint's centre: the sphere radius a one-view depth choice puts a marker on.
    Equal to the bone lengths when the markers sit at the joint centres. Returns {joint: metres}."""
    puppet = skel.puppet
    if R_local is None:
        R_local = np.tile(np.eye(3), (len(puppet.joints), 1, 1))
    points = joint_points(skel, *skel.forward(R_local))
    return {i: float(np.linalg.norm(points[i] - points[j.parent])) for i, j in enumerate(puppet.joints)
            if j.parent >= 0}


def limb_reaches(skel, *, samples=REACH_SAMPLES):
    """Per joint below the torso, the distances from its parent's point to its own that a one-view depth choice
    tries (see :func:`limb_reach`): {joint: tuple of metres}. The distance depends only on the joint's own
    rotation; a hinge whose marker sits off its centre swings the marker toward or away from the parent as it
    bends, so its distance is taken at ``samples`` angles across its range (distinct to half a percent of the
    height); every other joint has its rest distance."""
    puppet = skel.puppet
    rest = np.tile(np.eye(3), (len(puppet.joints), 1, 1))
    reach = limb_reach(skel, rest)
    off = dict(zip((int(i) for i in skel.marker_joints), puppet.off_centre_markers()))
    out = {}
    for i, r in reach.items():
        j = puppet.joints[i]
        radii = [r]
        if j.dof == "hinge" and off.get(i, False):
            for theta in np.linspace(j.limits[0, 0], j.limits[0, 1], samples):
                R_local = rest.copy()
                R_local[i] = matrix_from_axis_angle(j.axis, float(theta))
                d = limb_reach(skel, R_local)[i]
                if all(abs(d - x) > 0.005 * puppet.height_m for x in radii):
                    radii.append(d)
        out[i] = tuple(radii)
    return out


def joint_points(skel, R_world, origin):
    """Per joint, the point a one-view depth choice places (N, 3): the marker's centre for a joint with a marker
    whose centre is not fixed to the torso, else the joint's centre (see :func:`limb_reach`)."""
    rigid = np.array(skel.puppet.rigid_joints())
    out = np.array(origin)
    markers = skel.markers_from_frames(R_world, origin)
    for m, i in enumerate(skel.marker_joints):
        if not rigid[i]:
            out[i] = markers[m]
    return out


def torso_hypotheses(skel: Skeleton, uv, observed, rigid_rows, model_rigid, *, R_cam_from_rig=None,
                     t_cam_from_rig=None, locked=False, max_combos=27):
    """Ranked camera-from-root transforms for all cameras at once.

    In free-view mode each camera's PnP candidates are combined; in locked-rig mode every candidate of every
    camera is carried through the rig to all cameras. Returns a list of (score, R (C, 3, 3), t (C, 3)) sorted
    by score (torso reprojection plus limb triangulation error, normalised units), each with the limb
    markers triangulated under it (M, 3) (NaN for torso rows and unseen markers); empty when a camera (free
    views) sees fewer than MIN_PNP_POINTS torso markers, or (locked rig) every camera does and fewer than three
    torso markers are seen by two cameras.
    """
    C, M = observed.shape
    rigid_rows = list(rigid_rows)
    per_cam = []
    full_normal = plane_normal(model_rigid)
    for c in range(C):
        rows = [m for m in rigid_rows if observed[c, m]]
        if len(rows) < MIN_PNP_POINTS:
            per_cam.append([])
            continue
        idx = [rigid_rows.index(m) for m in rows]
        normal = full_normal if len(idx) == len(rigid_rows) else None
        per_cam.append(view_candidates(model_rigid[idx], uv[c, rows], normal=normal))
    if locked:
        Rc0, tc0 = R_cam_from_rig, t_cam_from_rig
        transforms = []
        triangulated = rig_torso_views(uv, observed, rigid_rows, model_rigid, Rc0, tc0) if C >= 2 else None
        if triangulated is not None:
            transforms.append(triangulated)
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
    if not transforms:
        return []
    R = np.stack([r for r, _ in transforms])  # (K, C, 3, 3)
    t = np.stack([t for _, t in transforms])
    score = kernel_init.score_views(R, t, np.ascontiguousarray(model_rigid, dtype=float),
                                    np.ascontiguousarray(uv[:, rigid_rows]), np.ascontiguousarray(observed[:, rigid_rows]))
    limb_rows = [m for m in range(M) if m not in set(rigid_rows)]
    points = np.full((len(R), M, 3), np.nan)
    if C >= 2 and limb_rows:
        pts, rms = triangulate(uv[:, limb_rows], observed[:, limb_rows], R, t)
        points[:, limb_rows] = pts
        seen = np.isfinite(rms)
        score = score + np.where(seen, rms, 0.0).sum(axis=1) / np.maximum(seen.sum(axis=1), 1)
    order = np.argsort(score)
    return [(float(score[k]), R[k], t[k], points[k]) for k in order if np.isfinite(score[k])]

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


def ray_sphere(ray, centre, radius):
    """Points at ``radius`` from ``centre`` on the ray s * ray (s > 0); the closest point when it misses."""
    b = float(ray @ centre)
    disc = b * b - (float(centre @ centre) - radius * radius)
    if disc <= 0.0:
        return [ray * max(b, 1e-6)]
    root = math.sqrt(disc)
    return [ray * s for s in (b - root, b + root) if s > 1e-6] or [ray * max(b, 1e-6)]


def implausibility(skel, R_local, hinge):
    """Limit violation (radians) plus a weak pull toward the rest pose in prior sigmas, to break ties."""
    angle = np.array([np.linalg.norm(compact_axis_angle_from_matrix(R)) for R in R_local])
    spread = np.bincount(skel.dof_joint, weights=skel.dof_sigma, minlength=len(angle)) / np.maximum(skel.dof_count, 1)
    prior = np.sum(np.divide(angle, spread, out=np.zeros_like(angle), where=skel.dof_count > 0) ** 2)
    return float(violations(skel, R_local, hinge).sum()) + PRIOR_WEIGHT * prior


def complete_from_single_views(skel: Skeleton, points, uv, observed, R, t):
    """Fill in, in place, limb markers that only one camera sees: on that camera's ray, at the bone's length
    from the parent joint, on whichever side (toward or away from the camera) gives the more plausible pose.

    points : (M, 3) root frame, NaN where unknown; the other arguments as for :func:`triangulate`.
    Returns {row: the other side's point} for the rows filled in where the ray met the sphere twice (their
    depth is a guess: the image cannot tell the two sides apart).
    """
    puppet = skel.puppet
    rigid = puppet.rigid_joints()
    row_of = {int(j): m for m, j in enumerate(skel.marker_joints)}
    reach = limb_reach(skel) if skel.has_marker_offsets else None
    others = {}
    for m, i in enumerate(skel.marker_joints):
        i = int(i)
        if np.isfinite(points[m, 0]) or rigid[i] or observed[:, m].sum() != 1:
            continue
        parent = puppet.joints[i].parent
        if parent in row_of and np.isfinite(points[row_of[parent], 0]):
            centre = points[row_of[parent]]
        elif rigid[parent]:
            centre = skel.forward(np.tile(np.eye(3), (len(puppet.joints), 1, 1)))[1][parent]
        else:
            continue
        c = int(np.flatnonzero(observed[:, m])[0])
        cam = -R[c].T @ t[c]
        d = R[c].T @ np.r_[uv[c, m], 1.0]
        d /= np.linalg.norm(d)
        length = float(np.linalg.norm(puppet.joints[i].offset_m)) if reach is None else reach[i]
        options = [cam + s for s in ray_sphere(d, centre - cam, length)]
        scored = []
        for X in options:
            trial = points.copy()
            trial[m] = X
            scored.append((implausibility(skel, *pose_from_points(skel, trial)), X))
        scored.sort(key=lambda s: s[0])
        points[m] = scored[0][1]
        if len(scored) > 1:
            others[m] = scored[1][1]
    return others
