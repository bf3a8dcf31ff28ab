import numpy as np
import pytest

from puppetcam.export.overlay import draw_fit
from puppetcam.solve import solve
from puppetcam.synth.problems import make_problem


def test_draw_fit_marks_the_markers(puppet, rng):
    pr = make_problem(puppet, rng, noise_px=0.0)
    result = solve(puppet, pr.points_px, pr.cameras)
    cam = pr.cameras[0]
    blank = np.full((cam.height, cam.width, 3), 48, np.uint8)
    img = draw_fit(blank, puppet, cam, result.views[0], result.pose, measured_px=pr.points_px[0],
                   residuals_px=result.residuals_px[0])
    assert img.shape == blank.shape and np.all(blank == 48)  # drawn on a copy
    for x, y in pr.points_px[0][np.isfinite(pr.points_px[0, :, 0])]:
        assert np.any(img[int(round(y)), int(round(x))] != 48)  # a filled disc on every measured marker
    assert np.all(img[0, 0] == 48)


def test_draw_fit_rejects_a_grey_image(puppet, rng):
    pr = make_problem(puppet, rng)
    result = solve(puppet, pr.points_px, pr.cameras)
    with pytest.raises(ValueError, match="BGR"):
        draw_fit(np.zeros((10, 10), np.uint8), puppet, pr.cameras[0], result.views[0], result.pose)
