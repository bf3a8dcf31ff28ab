"""The marker detector on drawn discs and on synthetic renders with each disturbance."""

import cv2
import numpy as np
import pytest
from markers_helpers import draw_discs, hex_bgr, puppet_discs

from puppetcam.markers import MarkerDetector, default_profile
from puppetcam.synth.disturb import Degradation, clutter_background, degrade
from puppetcam.synth.problems import look_at, pinhole
from puppetcam.synth.raster import Raster
from puppetcam.synth.render import Hand, render_figure
from puppetcam.model.kinematics import joint_positions, rest_pose


@pytest.fixture(scope="module")
def detector(puppet):
    return MarkerDetector(default_profile(puppet), puppet.marker_names)


def test_discs_at_known_positions_are_found_sub_pixel(puppet, detector, rng):
    image, centres = puppet_discs(puppet, rng)
    det = detector.detect(image)
    err = np.linalg.norm(det.points_px - centres, axis=1)
    assert np.all(err < 0.15), err
    assert np.all(det.confidence > 0.5)
    assert det.label_mask.shape == image.shape[:2] and det.label_mask.dtype == np.uint8
    assert set(np.unique(det.label_mask)) <= set(range(len(puppet.marker_joints) + 1))


def test_touching_markers_of_different_colours_stay_apart(puppet, detector):
    cols = [hex_bgr(puppet.joints[i].colour_hex) for i in puppet.marker_joints[:2]]
    centres = np.array([[200.3, 200.6], [213.9, 200.2]])  # radius 7: the discs touch
    image = draw_discs((480, 640), centres, cols)
    det = detector.detect(image)
    assert np.linalg.norm(det.points_px[:2] - centres, axis=1).max() < 0.6


def test_empty_scene_keeps_shapes(puppet, detector):
    det = detector.detect(np.full((120, 160, 3), 128, np.uint8))
    m = len(puppet.marker_joints)
    assert det.points_px.shape == (m, 2) and np.isnan(det.points_px).all()
    assert det.confidence.shape == (m,) and not det.confidence.any()
    assert det.blobs.xy.shape == (0, 2)


def test_covered_marker_is_missing_and_others_found(puppet, detector, rng):
    image, centres = puppet_discs(puppet, rng)
    x, y = centres[4]
    cv2.rectangle(image, (int(x) - 12, int(y) - 12), (int(x) + 12, int(y) + 12), (140, 172, 224), -1)  # skin
    det = detector.detect(image)
    assert np.isnan(det.points_px[4]).all()
    others = np.delete(np.arange(len(centres)), 4)
    assert np.linalg.norm(det.points_px[others] - centres[others], axis=1).max() < 0.15


def test_prediction_picks_the_right_blob_among_same_coloured_ones(puppet, detector, rng):
    image, centres = puppet_discs(puppet, rng)
    decoy = centres[0] + [0.0, 150.0]
    cv2.circle(image, (int(decoy[0] * 16), int(decoy[1] * 16)), 7 * 16,
               hex_bgr(puppet.joints[puppet.marker_joints[0]].colour_hex), -1, cv2.LINE_AA, 4)
    det = detector.detect(image, predicted_px=centres + 1.5)
    assert np.linalg.norm(det.points_px[0] - centres[0]) < 0.2
    pred = centres.copy()
    pred[0] = decoy + 2.0
    det = detector.detect(image, predicted_px=pred)
    assert np.linalg.norm(det.points_px[0] - decoy) < 0.2


def test_region_of_interest_gives_the_same_points(puppet, detector, rng):
    image, centres = puppet_discs(puppet, rng)
    full = detector.detect(image, predicted_px=centres + 1.0)
    roi = detector.detect(image, predicted_px=centres + 1.0, roi_margin_px=20)
    np.testing.assert_allclose(roi.points_px, full.points_px, atol=1e-9)
    x0, y0, x1, y1 = roi.roi
    assert (x1 - x0) * (y1 - y0) < image.shape[0] * image.shape[1]


@pytest.mark.parametrize("image, problem", [
    (np.zeros((10, 10, 3), np.float32), "uint8"),
    (np.zeros((10, 10), np.uint8), "shape"),
    (np.zeros((10, 10, 4), np.uint8), "shape"),
    (np.zeros((0, 0, 3), np.uint8), "empty"),
    ([[0, 0, 0]], "numpy array"),
])
def test_bad_images_are_refused(detector, image, problem):
    with pytest.raises(ValueError, match=problem):
        detector.detect(image)


def test_bad_predictions_are_refused(detector):
    with pytest.raises(ValueError, match="predicted_px"):
        detector.detect(np.zeros((10, 10, 3), np.uint8), predicted_px=np.zeros((3, 2)))


# --- renders with one disturbance at a time ------------------------------------------------------------

CLEAN = Degradation(gain=1.0, white_balance_rgb=(1.0, 1.0, 1.0), blur_sigma_px=0.5, noise_sigma=0.0,
                    jpeg_quality=None)
DISTURBANCES = {
    "clean": ({}, {}),
    "noise": ({"noise_sigma": 0.015}, {}),
    "blur": ({"blur_sigma_px": 1.2}, {}),
    "dark": ({"gain": 0.7}, {}),
    "bright": ({"gain": 1.2}, {}),
    "white_balance": ({"white_balance_rgb": (1.04, 1.0, 0.96)}, {}),
    "jpeg": ({"jpeg_quality": 75}, {}),
    "clutter": ({}, {"clutter": True}),
    "distractors": ({}, {"distractors": True}),
    "hand": ({}, {"hand": True}),
}


def _scene(puppet, rng, degr, scene):
    camera = pinhole(640, 480, 600.0)
    raster = Raster(camera.K, 640, 480)
    view = look_at(np.array([0.05, 0.08, 0.7]), np.zeros(3))
    hues = [0.0, 140.0, 250.0] if scene.get("distractors") else []
    bg = clutter_background(640, 480, rng, clutter=scene.get("clutter", False) or bool(hues),
                            distractor_hues_deg=hues)
    hand = None
    if scene.get("hand"):  # the palm just in front of the left wrist, fingers up
        wrist = joint_positions(puppet, rest_pose(puppet))[puppet.index("l_wrist")]
        eye = np.array([0.05, 0.08, 0.7])
        hand = Hand(wrist + 0.1 * (eye - wrist) / np.linalg.norm(eye - wrist),
                    np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]))
    truth = render_figure(raster, puppet, rest_pose(puppet), view, camera, hand=hand, background_rgb=bg)
    fields = dict(CLEAN.__dict__)
    fields.update(degr)
    return degrade(raster.colour, rng, Degradation(**fields)), truth


@pytest.mark.parametrize("name", list(DISTURBANCES))
def test_each_disturbance(puppet, detector, rng, name):
    image, truth = _scene(puppet, rng, *DISTURBANCES[name])
    det = detector.detect(image, predicted_px=truth.projections_px + 1.0)
    visible = truth.visible_fraction >= 0.95
    assert visible.sum() >= 8
    err = np.linalg.norm(det.points_px - truth.projections_px, axis=1)
    assert np.all(err[visible] < 1.0), (name, err[visible])
    hidden = truth.visible_fraction < 0.05
    assert np.isnan(det.points_px[hidden]).all()
    if name == "hand":
        assert hidden.any(), "the hand should hide a marker in this scene"


def test_markers_hidden_by_the_figure_itself_are_missing(puppet, detector, rng):
    camera = pinhole(640, 480, 600.0)
    raster = Raster(camera.K, 640, 480)
    view = look_at(np.array([0.7, 0.0, 0.0]), np.zeros(3))  # from the side: the far limbs are hidden
    truth = render_figure(raster, puppet, rest_pose(puppet), view, camera)
    image = degrade(raster.colour, rng, CLEAN)
    det = detector.detect(image, predicted_px=truth.projections_px)
    hidden = truth.visible_fraction < 0.05
    assert hidden.sum() >= 2
    assert np.isnan(det.points_px[hidden]).all()


def test_flipped_views_are_accepted(puppet, detector, rng):
    image, centres = puppet_discs(puppet, rng)
    det = detector.detect(image[:, ::-1])
    flipped = centres.copy()
    flipped[:, 0] = image.shape[1] - 1 - centres[:, 0]
    assert np.linalg.norm(det.points_px - flipped, axis=1).max() < 0.15
