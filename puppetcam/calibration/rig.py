"""Relative poses of several calibrated cameras from a ChArUco board seen by two or more of them at once.

1. In every lockstep set, find the board in each camera and solve its pose (``solvePnP``, IPPE then LM).
2. Chain the cameras to the reference camera along the pairs that saw the board together most often
   (each pair's relative pose is the chordal mean over the sets they shared).
3. Refine all camera poses and all board poses together by minimising the reprojection error in pixels
   (``scipy.optimize.least_squares``, soft-L1 loss, sparse finite-difference Jacobian).

The rig frame is the reference camera's frame; units are the board's (metres). The result gives, per
camera, ``R_cam_from_rig`` (3, 3) and ``t_cam_from_rig`` (3,): ``X_cam = R_cam_from_rig @ X_rig + t``.
"""

from __future__ import annotations

import collections
import logging
import math

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix

from .intrinsics import MIN_CORNERS, BoardDetector
from .rig_file import RigCalibration, RigCamera
from ..model.rotations import mean_rotation

logger = logging.getLogger(__name__)


def collect_rig_views(framesets, spec, *, step=1, max_sets=None, progress=None):
    """Detect ``spec`` (a ChArUco board: corners must be identifiable) in every camera of every ``step``-th
    FrameSet. Returns a list of dicts camera id -> BoardView, one per set where two or more cameras saw it.
    progress : called as ``progress(examined, kept)``."""
    if spec.kind != "charuco":
        raise ValueError("a rig calibration needs a ChArUco board: a plain chessboard's corners cannot be "
                         "matched between cameras reliably (its pattern looks the same turned round)")
    detector = BoardDetector(spec)
    kept, examined = [], 0
    for i, frameset in enumerate(framesets):
        if i % step:
            continue
        if max_sets is not None and examined >= max_sets:
            break
        examined += 1
        seen = {}
        for cid, frame in zip(frameset.camera_ids, frameset.frames):
            if frame is None:
                continue
            view = detector.detect(frame.image, frame.index)
            if view.n >= MIN_CORNERS:
                seen[cid] = view
        if len(seen) >= 2:
            kept.append(seen)
        if progress is not None:
            progress(examined, len(kept))
    return kept


def _pose(view, intr):
    ok, rvec, tvec = cv2.solvePnP(view.object_points, view.image_points, intr.K, intr.dist,
                                  flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        return None
    rvec, tvec = cv2.solvePnPRefineLM(view.object_points, view.image_points, intr.K, intr.dist, rvec, tvec)
    R, _ = cv2.Rodrigues(rvec)
    return R, tvec.ravel()


def _initial_rig(poses, camera_ids, reference):
    """Chain every camera to the reference through the most co-visible pairs: dict id -> (R, t)."""
    pair_sets = collections.defaultdict(list)
    for seen in poses:
        ids = sorted(seen)
        for a in ids:
            for b in ids:
                if a != b:
                    Ra, ta = seen[a]
                    Rb, tb = seen[b]
                    R_ba = Rb @ Ra.T
                    pair_sets[(a, b)].append((R_ba, tb - R_ba @ ta))
    rig = {reference: (np.eye(3), np.zeros(3))}
    frontier = [reference]
    while frontier:
        best = None
        for a in frontier:
            for b in camera_ids:
                if b not in rig and (a, b) in pair_sets:
                    n = len(pair_sets[(a, b)])
                    if best is None or n > best[0]:
                        best = (n, a, b)
        if best is None:
            break
        _, a, b = best
        rel = pair_sets[(a, b)]
        R_ba = mean_rotation(np.array([r for r, _ in rel]))
        t_ba = np.median(np.array([t for _, t in rel]), axis=0)
        Ra, ta = rig[a]
        rig[b] = (R_ba @ Ra, R_ba @ ta + t_ba)
        frontier.append(b)
    missing = [c for c in camera_ids if c not in rig]
    if missing:
        raise ValueError(f"cameras {missing} never saw the board together with the others; record the board "
                         "where these cameras and at least one other see it at the same time")
    return rig


def estimate_rig(observations, intrinsics, *, reference=None, board=None):
    """Estimate the rig from ``observations`` (as returned by :func:`collect_rig_views`) and ``intrinsics``
    (dict camera id -> Intrinsics). Returns a :class:`~puppetcam.calibration.rig_file.RigCalibration`."""
    camera_ids = list(intrinsics)
    if len(camera_ids) < 2:
        raise ValueError("a rig needs at least two cameras")
    reference = camera_ids[0] if reference is None else reference
    if reference not in intrinsics:
        raise ValueError(f"reference camera {reference!r} is not one of {camera_ids}")
    poses, used = [], []
    for seen in observations:
        unknown = set(seen) - set(intrinsics)
        if unknown:
            raise ValueError(f"no intrinsics for cameras {sorted(unknown)}")
        solved = {}
        for cid, view in seen.items():
            pose = _pose(view, intrinsics[cid])
            if pose is not None:
                solved[cid] = pose
        if len(solved) >= 2:
            poses.append(solved)
            used.append({cid: seen[cid] for cid in solved})
    if len(poses) < 1:
        raise ValueError("no set in which two or more cameras saw the board")
    rig0 = _initial_rig(poses, camera_ids, reference)
    others = [c for c in camera_ids if c != reference]
    # board pose in the rig frame per set, from the camera that saw most corners
    boards0 = []
    for seen, solved in zip(used, poses):
        best = max(solved, key=lambda c: seen[c].n)
        Rc, tc = rig0[best]
        Rb, tb = solved[best]
        boards0.append((Rc.T @ Rb, Rc.T @ (tb - tc)))
    x0 = []
    for c in others:
        x0 += list(cv2.Rodrigues(rig0[c][0])[0].ravel()) + list(rig0[c][1])
    for Rb, tb in boards0:
        x0 += list(cv2.Rodrigues(Rb)[0].ravel()) + list(tb)
    x0 = np.array(x0, float)
    obs = [(s, cid, view) for s, seen in enumerate(used) for cid, view in seen.items()]
    col_of = {c: 6 * k for k, c in enumerate(others)}
    nb = 6 * len(others)

    def residuals(x):
        out = []
        for s, cid, view in obs:
            rb, tb = x[nb + 6 * s: nb + 6 * s + 3], x[nb + 6 * s + 3: nb + 6 * s + 6]
            Rb, _ = cv2.Rodrigues(rb)
            if cid == reference:
                R, t = Rb, tb
            else:
                k = col_of[cid]
                Rc, _ = cv2.Rodrigues(x[k:k + 3])
                R, t = Rc @ Rb, Rc @ tb + x[k + 3:k + 6]
            intr = intrinsics[cid]
            proj, _ = cv2.projectPoints(view.object_points, cv2.Rodrigues(R)[0], t, intr.K, intr.dist)
            out.append((proj.reshape(-1, 2) - view.image_points).ravel())
        return np.concatenate(out)

    n_res = sum(2 * v.n for _, _, v in obs)
    sparsity = lil_matrix((n_res, x0.size), dtype=int)
    row = 0
    for s, cid, view in obs:
        rows = slice(row, row + 2 * view.n)
        sparsity[rows, nb + 6 * s: nb + 6 * s + 6] = 1
        if cid != reference:
            sparsity[rows, col_of[cid]: col_of[cid] + 6] = 1
        row += 2 * view.n
    fit = least_squares(residuals, x0, jac_sparsity=sparsity, loss="soft_l1", f_scale=1.0, x_scale="jac",
                        method="trf", max_nfev=200)
    res = residuals(fit.x).reshape(-1, 2)
    per_cam_sq = collections.defaultdict(list)
    row = 0
    for _, cid, view in obs:
        per_cam_sq[cid].append(np.sum(res[row:row + view.n] ** 2, axis=1))
        row += view.n
    cameras = []
    for cid in camera_ids:
        if cid == reference:
            R, t = np.eye(3), np.zeros(3)
        else:
            k = col_of[cid]
            R, t = cv2.Rodrigues(fit.x[k:k + 3])[0], fit.x[k + 3:k + 6].copy()
        sq = np.concatenate(per_cam_sq[cid]) if per_cam_sq[cid] else np.zeros(0)
        cameras.append(RigCamera(camera_id=cid, R_cam_from_rig=R, t_cam_from_rig=t, intrinsics=intrinsics[cid],
                                 rms_px=float(math.sqrt(sq.mean())) if sq.size else math.nan,
                                 observations=len(per_cam_sq[cid])))
    rms = float(math.sqrt(np.mean(np.sum(res ** 2, axis=1))))
    logger.info("rig: %d cameras, %d sets, RMS %.3f px (%s)", len(camera_ids), len(used), rms, fit.message)
    return RigCalibration(reference=reference, cameras=tuple(cameras), rms_px=rms, sets=len(used), board=board)
