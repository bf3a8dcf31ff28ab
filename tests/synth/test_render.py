"""The renderer: ground truth consistent with the projections, occlusion, disturbances."""

import numpy as np
import pytest

from puppetcam.model.kinematics import joint_positions, rest_pose
from puppetcam.synth.disturb import Degradation, clutter_background, degrade, random_degradation
from puppetcam.synth.problems import look_at, pinhole, project_points, random_pose
from puppetcam.synth.raster import Raster
from puppetcam.synth.render import Hand, render_figure


@pytest.fixture(scope="module")
def camera():
    return pinhole(640, 480, 600.0)


@pytest.fixture(scope="module")
def raster(camera):
    return Raster(camera.K, 640, 480)


def test_truth_matches_project_points(puppet, camera, raster, rng):
    for _ in range(3):
        pose = random_pose(puppet, rng, scale=0.5)
        view = look_at(rng.normal(0, 0.2, 3) + [0.0, 0.0, 0.7], np.zeros(3))
        truth = render_figure(raster, puppet, pose, view, camera)
        expected = project_points(puppet, pose, [view], [camera])[0]
        np.testing.assert_allclose(truth.projections_px, expected, atol=1e-9)
        assert truth.markers_cam.shape == (len(puppet.marker_joints), 3)
        assert np.all((truth.visible_fraction >= 0) & (truth.visible_fraction <= 1))


def test_marker_pixels_sit_on_their_projection(puppet, camera, raster):
    view = look_at(np.array([0.0, 0.05, 0.7]), np.zeros(3))
    truth = render_figure(raster, puppet, rest_pose(puppet), view, camera)
    for m in np.flatnonzero(truth.visible_fraction > 0.97):
        ys, xs = np.nonzero(raster.ids == m)
        assert np.hypot(xs.mean() - truth.projections_px[m, 0], ys.mean() - truth.projections_px[m, 1]) < 0.3
        assert abs(np.sqrt(len(xs) / np.pi) - truth.radius_px[m]) < 0.5


def test_hand_in_front_hides_a_marker(puppet, camera, raster):
    eye = np.array([0.0, 0.05, 0.7])
    view = look_at(eye, np.zeros(3))
    wrist = joint_positions(puppet, rest_pose(puppet))[puppet.index("r_wrist")]
    hand = Hand(wrist + 0.1 * (eye - wrist) / np.linalg.norm(eye - wrist),
                np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]))
    clear = render_figure(raster, puppet, rest_pose(puppet), view, camera)
    hidden = render_figure(raster, puppet, rest_pose(puppet), view, camera, hand=hand)
    m = puppet.marker_names.index("r_wrist")
    assert clear.visible_fraction[m] > 0.9 and clear.visible[m]
    assert hidden.visible_fraction[m] < 0.05 and not hidden.visible[m]
    skin = np.isin(raster.ids, [-3]).sum()
    assert skin > 500


def test_marker_behind_the_camera_or_outside_is_not_visible(puppet, camera, raster):
    view = look_at(np.array([0.0, 0.0, 0.12]), np.zeros(3))  # so close that much of the figure is out of view
    truth = render_figure(raster, puppet, rest_pose(puppet), view, camera)
    outside = ~np.isfinite(truth.projections_px[:, 0])
    assert outside.any()
    assert not truth.visible[outside].any()


def test_degradation_and_background(rng):
    bg = clutter_background(320, 240, rng, distractor_hues_deg=[0.0, 120.0])
    assert bg.shape == (240, 320, 3) and bg.dtype == np.float32 and 0 <= bg.min() and bg.max() <= 1
    img = degrade(bg, rng, random_degradation(rng))
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    dark = degrade(bg, rng, Degradation(gain=0.5, noise_sigma=0.0, jpeg_quality=None))
    bright = degrade(bg, rng, Degradation(gain=1.0, noise_sigma=0.0, jpeg_quality=None))
    assert dark.mean() < 0.6 * bright.mean()
    warm = degrade(bg, rng, Degradation(white_balance_rgb=(1.2, 1.0, 0.8), noise_sigma=0.0, jpeg_quality=None))
    assert warm[:, :, 2].mean() > bright[:, :, 2].mean() and warm[:, :, 0].mean() < bright[:, :, 0].mean()


def test_rendering_is_deterministic(puppet, camera, raster):
    images = []
    for _ in range(2):
        rng = np.random.default_rng(5)
        bg = clutter_background(640, 480, rng)
        render_figure(raster, puppet, rest_pose(puppet), look_at([0, 0, 0.7], [0, 0, 0]), camera, background_rgb=bg)
        images.append(degrade(raster.colour, rng, random_degradation(rng)))
    assert np.array_equal(images[0], images[1])
