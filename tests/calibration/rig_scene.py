"""Three cameras around a board, with known poses, and the board rendered into each (test helper)."""

import functools

import cv2
import numpy as np

from charuco_render import BoardRenderer, texture_for
from calib_scene import CHARUCO, DIST_TRUE, SIZE
from puppetcam.model.camera import Intrinsics


def look_at(centre, target):
    """(R_cam_from_rig, t_cam_from_rig) for a camera at ``centre`` looking at ``target`` (y down)."""
    z = np.asarray(target, float) - centre
    z /= np.linalg.norm(z)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])  # rows: the camera axes in the rig frame
    return R, -R @ centre


CENTRES = {"cam0": np.zeros(3), "cam1": np.array([0.28, -0.04, 0.03]), "cam2": np.array([-0.22, 0.05, 0.06])}
KS = {
    "cam0": np.array([[612.0, 0, 327.5], [0, 608.0, 236.5], [0, 0, 1]]),
    "cam1": np.array([[580.0, 0, 316.0], [0, 581.0, 244.0], [0, 0, 1]]),
    "cam2": np.array([[640.0, 0, 322.0], [0, 636.0, 238.0], [0, 0, 1]]),
}


def truth():
    """dict camera id -> (R_cam_from_rig, t_cam_from_rig); cam0 is the rig frame."""
    out = {"cam0": (np.eye(3), np.zeros(3))}
    for cid in ("cam1", "cam2"):
        out[cid] = look_at(CENTRES[cid], [0.0, 0.0, 0.7])
    return out


def intrinsics():
    return {cid: Intrinsics(K, DIST_TRUE, *SIZE) for cid, K in KS.items()}


@functools.lru_cache(maxsize=None)
def scene(n_sets=10, seed=11):
    """Tuple of sets, each a dict camera id -> image (BGR), the board moving in front of all three cameras."""
    rng = np.random.default_rng(seed)
    texture, origin, extent = texture_for(CHARUCO)
    renderers = {cid: BoardRenderer(K, DIST_TRUE, SIZE, texture, texture_origin_m=origin, texture_extent_m=extent)
                 for cid, K in KS.items()}
    poses = truth()
    centre = np.array([CHARUCO.size_m[0] / 2, CHARUCO.size_m[1] / 2, 0.0])
    sets = []
    for _ in range(n_sets):
        R_rig_board, _ = cv2.Rodrigues(np.radians(rng.uniform(-25, 25, 3)) * [1, 1, 0.5])
        where = np.array([rng.uniform(-0.08, 0.08), rng.uniform(-0.06, 0.06), rng.uniform(0.6, 0.75)])
        t_rig_board = where - R_rig_board @ centre
        images = {}
        for cid, (Rc, tc) in poses.items():
            images[cid] = renderers[cid].render(Rc @ R_rig_board, Rc @ t_rig_board + tc, rng=rng)
        sets.append(images)
    return tuple(sets)
