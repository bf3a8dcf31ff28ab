"""Intrinsic calibration recovers a known camera from rendered board views."""

import cv2
import numpy as np
import pytest

from calib_scene import CHARUCO, CHESSBOARD, DIST_TRUE, K_TRUE, SIZE, views
from puppetcam import PuppetcamWarning
from puppetcam.calibration.intrinsics import (BoardDetector, BoardView, calibrate_views, collect_views, coverage,
                                              select_views)


def assert_recovers_camera(result):
    K = result.intrinsics.K
    w, h = SIZE
    assert K[0, 0] == pytest.approx(K_TRUE[0, 0], rel=0.01)
    assert K[1, 1] == pytest.approx(K_TRUE[1, 1], rel=0.01)
    assert abs(K[0, 2] - K_TRUE[0, 2]) < 0.01 * w
    assert abs(K[1, 2] - K_TRUE[1, 2]) < 0.01 * h
    assert result.rms_px < 0.5
    assert (result.intrinsics.width, result.intrinsics.height) == SIZE and result.intrinsics.calibrated


def test_charuco_views_recover_focal_length_and_principal_point(charuco_views):
    found, size, examined = collect_views(charuco_views, CHARUCO)
    assert size == SIZE and examined == 25 and len(found) >= 23
    result = calibrate_views(found, size, CHARUCO, frames_examined=examined)  # no PuppetcamWarning: good views
    assert_recovers_camera(result)
    assert result.intrinsics.dist[0] == pytest.approx(DIST_TRUE[0], abs=0.03)  # k1, the dominant term
    assert not result.k3_fixed and result.warnings == ()
    assert result.coverage >= 0.5 and result.max_tilt_deg > 30
    assert "RMS reprojection error" in result.summary()


def test_detected_corners_match_the_rendered_truth():
    image, R, t = views(CHARUCO, 25, 1)[0]
    view = BoardDetector(CHARUCO).detect(image)
    truth, _ = cv2.projectPoints(view.object_points, cv2.Rodrigues(R)[0], t, K_TRUE, DIST_TRUE)
    err = np.linalg.norm(truth.reshape(-1, 2) - view.image_points, axis=1)
    assert view.n >= 30 and err.mean() < 0.2 and err.max() < 0.6


def test_chessboard_views_recover_the_camera():
    images = [image for image, _, _ in views(CHESSBOARD, 16, 2)]
    found, size, examined = collect_views(images, CHESSBOARD)
    assert len(found) >= 14 and all(v.n == CHESSBOARD.n_corners for v in found)
    result = calibrate_views(found, size, CHESSBOARD, frames_examined=examined)
    assert_recovers_camera(result)


def test_few_views_warn_and_fix_k3(charuco_views):
    found, size, _ = collect_views(charuco_views[:6], CHARUCO)
    with pytest.warns(PuppetcamWarning, match="only 6 usable views"):
        result = calibrate_views(found, size, CHARUCO)
    assert result.k3_fixed and result.intrinsics.dist[4] == 0.0
    assert any("only 6 usable views" in w for w in result.warnings)


def test_views_that_are_too_alike_warn():
    images = [image for image, _, _ in views(CHARUCO, 12, 3, tilt=(0.0, 4.0), spread=0.15)]
    found, size, _ = collect_views(images, CHARUCO)
    with pytest.warns(PuppetcamWarning) as record:
        result = calibrate_views(found, size, CHARUCO)
    messages = " ".join(str(r.message) for r in record)
    assert "too alike" in messages and "reached only" in messages
    assert result.max_tilt_deg < 20 and result.coverage < 0.5


def test_too_few_views_is_an_error(charuco_views):
    found, size, _ = collect_views(charuco_views[:3], CHARUCO)
    with pytest.raises(ValueError, match="at least 4 views"):
        calibrate_views(found, size, CHARUCO)
    blank = np.full((480, 640, 3), 128, np.uint8)
    assert collect_views([blank, blank], CHARUCO)[0] == []
    with pytest.raises(ValueError, match="no frames"):
        collect_views([], CHARUCO)


def test_progress_and_step(charuco_views):
    calls = []
    found, _, examined = collect_views(charuco_views, CHARUCO, step=5, progress=lambda e, f: calls.append((e, f)))
    assert examined == 5 and [c[0] for c in calls] == [1, 2, 3, 4, 5] and calls[-1][1] == len(found)


def _projected_view(R, t, k):
    obj = CHARUCO.object_points()
    px, _ = cv2.projectPoints(obj, cv2.Rodrigues(R)[0], t, K_TRUE, DIST_TRUE)
    return BoardView(k, px.reshape(-1, 2), obj, np.arange(len(obj)))


def test_view_selection_keeps_the_spread():
    # 4 clusters of 15 identical-ish views (one per image quadrant); selecting 8 must keep all quadrants
    rng = np.random.default_rng(5)
    all_views = []
    for qx, qy in [(-1, -1), (1, -1), (-1, 1), (1, 1)]:
        for _ in range(15):
            R, _ = cv2.Rodrigues(rng.normal(0, 0.02, 3))
            t = np.array([qx * 0.08 - 0.12, qy * 0.06 - 0.09, 0.5]) + rng.normal(0, 0.002, 3)
            all_views.append(_projected_view(R, t, len(all_views)))
    chosen = select_views(all_views, SIZE, max_views=8)
    assert len(chosen) == 8
    quadrants = {(v.image_points[:, 0].mean() > 320, v.image_points[:, 1].mean() > 240) for v in chosen}
    assert len(quadrants) == 4
    assert coverage(chosen, SIZE) > coverage(all_views[:15], SIZE)
