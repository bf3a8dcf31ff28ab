"""Shared colours: joints wearing the same colour told apart by predicted positions, or reported ambiguous."""

import numpy as np
import pytest
from markers_helpers import draw_discs, grid_centres, hex_bgr

from puppetcam.markers import MarkerDetector, assign_by_prediction, profile_from_colours


def test_decidable_assignment():
    cand = np.array([[100.0, 100.0], [160.0, 100.0]])
    pred = np.array([[158.0, 103.0], [97.0, 99.0]])
    out = assign_by_prediction(cand, pred)
    assert list(out.index) == [1, 0] and not out.ambiguous.any()
    np.testing.assert_allclose(out.distance_px, [np.hypot(2, 3), np.hypot(3, 1)])


def test_nearly_equidistant_predictions_are_ambiguous():
    cand = np.array([[100.0, 100.0], [110.0, 100.0]])
    pred = np.array([[105.0, 100.0], [105.5, 100.0]])  # a swap costs less than the margin more
    out = assign_by_prediction(cand, pred, margin_px=3.0)
    assert out.ambiguous.all() and (out.index == -1).all()


def test_candidate_beyond_the_gate_is_left_out():
    out = assign_by_prediction(np.array([[0.0, 0.0], [300.0, 0.0]]), np.array([[2.0, 0.0], [100.0, 0.0]]),
                               gate_px=25.0)
    assert list(out.index) == [0, -1] and not out.ambiguous.any()


def test_one_blob_for_two_joints_goes_to_the_nearer_one():
    out = assign_by_prediction(np.array([[0.0, 0.0]]), np.array([[2.0, 0.0], [15.0, 0.0]]))
    assert list(out.index) == [0, -1] and not out.ambiguous.any()


def test_without_predictions_shared_colours_are_ambiguous():
    out = assign_by_prediction(np.array([[0.0, 0.0], [50.0, 0.0]]), np.full((2, 2), np.nan))
    assert out.ambiguous.all() and (out.index == -1).all()


def test_bad_gate_is_refused():
    with pytest.raises(ValueError, match="gate_px"):
        assign_by_prediction(np.zeros((1, 2)), np.zeros((1, 2)), gate_px=0)


@pytest.fixture
def shared(puppet):
    """A profile where each left limb marker shares its right twin's colour."""
    colours = {}
    for i in puppet.marker_joints:
        name = puppet.joints[i].name
        twin = "r_" + name[2:] if name.startswith("l_") else name
        colours[name] = puppet.joints[puppet.index(twin)].colour_hex
    return profile_from_colours(colours)


def _image(puppet, shared, rng):
    centres = grid_centres(len(puppet.marker_joints), rng)
    cols = []
    for n in puppet.marker_names:
        k = shared.colour_of(n)
        cols.append(hex_bgr(next(puppet.joints[puppet.index(j)].colour_hex for j in shared.colours[k].joints
                                 if not j.startswith("l_"))))
    return draw_discs((480, 640), centres, cols), centres


def test_detector_resolves_shared_colours_from_predictions(puppet, shared, rng):
    assert sum(c.shared for c in shared.colours) == 6
    image, centres = _image(puppet, shared, rng)
    det = MarkerDetector(shared, puppet.marker_names).detect(image, predicted_px=centres + rng.normal(0, 2, centres.shape))
    assert np.linalg.norm(det.points_px - centres, axis=1).max() < 0.2
    assert not det.ambiguous.any()


def test_detector_reports_ambiguity_instead_of_guessing(puppet, shared, rng):
    image, centres = _image(puppet, shared, rng)
    det = MarkerDetector(shared, puppet.marker_names).detect(image)  # no predictions
    names = puppet.marker_names
    limb = np.array([n.startswith(("l_", "r_")) for n in names])
    assert det.ambiguous[limb].all() and not det.ambiguous[~limb].any()
    assert np.isnan(det.points_px[limb]).all()
    assert np.linalg.norm(det.points_px[~limb] - centres[~limb], axis=1).max() < 0.2


def test_detector_ambiguous_when_predictions_coincide(puppet, shared):
    names = puppet.marker_names
    li, ri = names.index("l_wrist"), names.index("r_wrist")
    colour = hex_bgr(puppet.joints[puppet.index("r_wrist")].colour_hex)
    blobs = np.array([[300.0, 200.0], [314.0, 200.0]])
    image = draw_discs((480, 640), blobs, [colour, colour], radius=5.0)
    pred = np.full((len(names), 2), np.nan)
    pred[li], pred[ri] = [307.0, 201.0], [307.5, 200.0]  # both wrists predicted between the two blobs
    det = MarkerDetector(shared, names).detect(image, predicted_px=pred)
    assert det.ambiguous[li] and det.ambiguous[ri]
    assert np.isnan(det.points_px[[li, ri]]).all()
    pred[li], pred[ri] = [299.0, 201.0], [315.0, 199.0]  # apart: decidable
    det = MarkerDetector(shared, names).detect(image, predicted_px=pred)
    assert not det.ambiguous.any()
    assert np.linalg.norm(det.points_px[[li, ri]] - blobs, axis=1).max() < 0.2
