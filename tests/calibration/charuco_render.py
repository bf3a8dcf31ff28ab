"""Render a planar calibration board through a known pinhole camera with lens distortion (test helper).

For every output pixel the distorted pixel is undistorted to a ray (cv2.undistortPoints on a coarse grid,
interpolated, once per camera), the ray is intersected with the board plane (the inverse of the
plane-to-image homography [r1 r2 t]), and the
board texture is sampled there (cv2.remap). Rendering happens at ``supersample`` times the resolution and is
area-averaged down, which gives the anti-aliased edges a real lens and sensor would.
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.interpolate import RectBivariateSpline


class BoardRenderer:
    """K : (3, 3); dist : OpenCV coefficients; size : (width, height); texture : board image (grey uint8)
    covering ``texture_extent_m`` = (width_m, height_m) of the board plane starting at ``texture_origin_m``."""

    def __init__(self, K, dist, size, texture, *, texture_origin_m, texture_extent_m, supersample=2):
        self.K = np.asarray(K, float)
        self.dist = np.asarray(dist, float)
        self.size = tuple(size)
        self.texture = texture
        self.origin = np.asarray(texture_origin_m, float)
        self.extent = np.asarray(texture_extent_m, float)
        s = int(supersample)
        self.s = s
        w, h = self.size
        # pixel centres of the supersampled grid, in full-resolution pixel coordinates
        us = (np.arange(w * s) + 0.5) / s - 0.5
        vs = (np.arange(h * s) + 0.5) / s - 0.5
        # undistort a coarse grid exactly (iterative), then interpolate the smooth ray field (bicubic)
        step = 8.0
        cu = np.arange(-2 * step, w + 2 * step, step)
        cv = np.arange(-2 * step, h + 2 * step, step)
        cuu, cvv = np.meshgrid(cu, cv)
        coarse = np.stack([cuu.ravel(), cvv.ravel()], axis=1).reshape(-1, 1, 2)
        und = cv2.undistortPoints(coarse, self.K, self.dist,
                                  criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12))
        und = und.reshape(len(cv), len(cu), 2)
        fx = RectBivariateSpline(cv, cu, und[..., 0])(vs, us)
        fy = RectBivariateSpline(cv, cu, und[..., 1])(vs, us)
        self.rays = np.stack([fx.ravel(), fy.ravel(), np.ones(fx.size)], axis=1)  # (P, 3)
        # where the distortion model folds over (far outside the usable field) the coarse grid does not
        # reproject onto itself: mask those pixels
        rays = np.concatenate([und.reshape(-1, 2), np.ones((und.shape[0] * und.shape[1], 1))], axis=1)
        back, _ = cv2.projectPoints(rays.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), self.K, self.dist)
        ok = (np.linalg.norm(back.reshape(-1, 2) - coarse.reshape(-1, 2), axis=1) < 0.01).reshape(len(cv), len(cu))
        okf = RectBivariateSpline(cv, cu, ok.astype(float), kx=1, ky=1)(vs, us) > 0.999
        self.valid = okf.ravel()

    def render(self, R_cam_from_board, t_cam_from_board, *, rng, noise_sigma=2.0, background=128):
        w, h = self.size
        s = self.s
        H = np.column_stack([R_cam_from_board[:, 0], R_cam_from_board[:, 1], t_cam_from_board])  # plane -> ray
        Hinv = np.linalg.inv(H)
        b = self.rays @ Hinv.T
        with np.errstate(divide="ignore", invalid="ignore"):
            bx = b[:, 0] / b[:, 2]
            by = b[:, 1] / b[:, 2]
        # board point seen at the pixel must be in front of the camera: depth along the ray > 0
        in_front = b[:, 2] > 0
        th, tw = self.texture.shape[:2]
        mx = (bx - self.origin[0]) / self.extent[0] * tw - 0.5
        my = (by - self.origin[1]) / self.extent[1] * th - 0.5
        bad = ~(in_front & self.valid)
        mx[bad] = -10.0
        my[bad] = -10.0
        mapx = mx.reshape(h * s, w * s).astype(np.float32)
        mapy = my.reshape(h * s, w * s).astype(np.float32)
        big = cv2.remap(self.texture, mapx, mapy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                        borderValue=int(background))
        img = cv2.resize(big, (w, h), interpolation=cv2.INTER_AREA).astype(float)
        img += rng.normal(0.0, noise_sigma, img.shape)
        img = np.clip(np.rint(img), 0, 255).astype(np.uint8)
        return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)


def look_at_pose(rng, *, distance_m, tilt_deg, target_xy_m, board_center_m, max_roll_deg=20.0):
    """A camera-from-board pose: the board centre at ``distance_m`` roughly in front of the camera, shifted so
    that ``target_xy_m`` (in normalised camera-plane metres at that distance) is where the centre appears,
    the board tilted by ``tilt_deg`` about a random in-plane axis and rolled randomly."""
    axis_angle = rng.uniform(0, 2 * np.pi)
    axis = np.array([np.cos(axis_angle), np.sin(axis_angle), 0.0])
    R_tilt, _ = cv2.Rodrigues(axis * np.radians(tilt_deg))
    R_roll, _ = cv2.Rodrigues(np.array([0.0, 0.0, np.radians(rng.uniform(-max_roll_deg, max_roll_deg))]))
    R = R_tilt @ R_roll
    centre_cam = np.array([target_xy_m[0], target_xy_m[1], distance_m])
    t = centre_cam - R @ np.array([board_center_m[0], board_center_m[1], 0.0])
    return R, t


def texture_for(spec, *, dpi=200, margin_m=0.012):
    """The board drawn for rendering, with the plane extent it covers: (image, origin_m, extent_m)."""
    from puppetcam.calibration.board import draw_board

    image = draw_board(spec, dpi=dpi, margin_m=margin_m, label=False)
    # the drawing rounds squares and margins to whole pixels: take the scale from the pixels actually drawn
    square_px = round(spec.square_m * 1000 / 25.4 * dpi)
    margin_px = round(margin_m * 1000 / 25.4 * dpi)
    px_per_m = square_px / spec.square_m
    th, tw = image.shape[:2]
    assert tw == spec.squares_x * square_px + 2 * margin_px
    return image, (-margin_px / px_per_m, -margin_px / px_per_m), (tw / px_per_m, th / px_per_m)


def random_poses(spec, K, dist, size, n, rng, *, tilt_deg=(10.0, 50.0), distance_m=(0.35, 0.6), spread=0.8,
                 margin_px=12):
    """``n`` camera-from-board poses with the whole board inside the image (``margin_px`` from the edges),
    spread over the picture, tilted within ``tilt_deg``. Returns a list of (R, t)."""
    w, h = size
    centre = (spec.size_m[0] / 2, spec.size_m[1] / 2)
    outline = np.array([[0, 0, 0], [spec.size_m[0], 0, 0], [0, spec.size_m[1], 0], [spec.size_m[0], spec.size_m[1], 0]],
                       float)
    poses = []
    while len(poses) < n:
        d = rng.uniform(*distance_m)
        fx = K[0, 0]
        tx = rng.uniform(-spread, spread) * (w / 2) / fx * d
        ty = rng.uniform(-spread, spread) * (h / 2) / fx * d
        R, t = look_at_pose(rng, distance_m=d, tilt_deg=rng.uniform(*tilt_deg), target_xy_m=(tx, ty),
                            board_center_m=centre)
        px, _ = cv2.projectPoints(outline, cv2.Rodrigues(R)[0], t, K, dist)
        px = px.reshape(-1, 2)
        cam_z = (outline @ R.T + t)[:, 2]
        if (cam_z > 0.05).all() and (px[:, 0] > margin_px).all() and (px[:, 0] < w - margin_px).all() \
                and (px[:, 1] > margin_px).all() and (px[:, 1] < h - margin_px).all():
            poses.append((R, t))
    return poses
