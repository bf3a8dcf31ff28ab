"""A known camera and cached synthetic board views, shared by the calibration tests."""

import functools

import numpy as np

from charuco_render import BoardRenderer, random_poses, texture_for
from puppetcam.calibration.board import BoardSpec

SIZE = (640, 480)
K_TRUE = np.array([[612.0, 0.0, 327.5], [0.0, 608.0, 236.5], [0.0, 0.0, 1.0]])
DIST_TRUE = np.array([-0.28, 0.11, 0.0012, -0.0008, -0.02])
CHARUCO = BoardSpec(squares_x=8, squares_y=6, square_m=0.03, marker_m=0.022, dictionary="DICT_5X5_100")
CHESSBOARD = BoardSpec(kind="chessboard", squares_x=9, squares_y=7, square_m=0.025)


@functools.lru_cache(maxsize=None)
def renderer(spec):
    texture, origin, extent = texture_for(spec)
    return BoardRenderer(K_TRUE, DIST_TRUE, SIZE, texture, texture_origin_m=origin, texture_extent_m=extent)


@functools.lru_cache(maxsize=None)
def views(spec, n, seed, tilt=(10.0, 50.0), spread=0.8):
    """Tuple of (image, R_cam_from_board, t_cam_from_board) for ``n`` random views of ``spec``."""
    rng = np.random.default_rng(seed)
    poses = random_poses(spec, K_TRUE, DIST_TRUE, SIZE, n, rng, tilt_deg=tilt, spread=spread)
    r = renderer(spec)
    return tuple((r.render(R, t, rng=rng, noise_sigma=2.0), R, t) for R, t in poses)
