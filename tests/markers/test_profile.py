"""Colour profiles: defaults, files, learning, and errors."""

import json

import cv2
import numpy as np
import pytest
from markers_helpers import draw_discs, grid_centres, hue_bgr

from puppetcam import FileFormatError
from puppetcam.cli import main
from puppetcam.markers import (MarkerDetector, default_profile, learn_profile, load_positions, load_profile,
                               profile_from_colours, save_profile)
from puppetcam.markers.profile import hue_distance


def test_default_colours_are_distinct_and_far_apart(puppet):
    prof = default_profile(puppet)
    assert len(prof.colours) == len(puppet.marker_joints)
    hues = np.array([c.hue_deg for c in prof.colours])
    gaps = [hue_distance(h, np.delete(hues, k)).min() for k, h in enumerate(hues)]
    assert min(gaps) >= 22.0
    assert all(c.hue_tolerance_deg <= 0.5 * g + 1e-9 for c, g in zip(prof.colours, gaps))


def test_profile_file_round_trip(puppet, tmp_path):
    prof = default_profile(puppet)
    save_profile(tmp_path / "p.json", prof)
    doc = json.loads((tmp_path / "p.json").read_text())
    assert doc["format"] == "puppetcam.colours" and doc["version"] == 2
    back = load_profile(tmp_path / "p.json")
    assert back.joints == prof.joints
    np.testing.assert_allclose([c.hue_deg for c in back.colours], [c.hue_deg for c in prof.colours], atol=1e-3)


@pytest.mark.parametrize("edit, field", [
    (lambda d: "not json {", ""),
    (lambda d: {**d, "format": "puppetcam.other"}, "format"),
    (lambda d: {**d, "version": 99}, "version"),
    (lambda d: {**d, "colours": []}, "colours"),
    (lambda d: {**d, "marker_radius_px": [5]}, "marker_radius_px"),
    (lambda d: {**d, "marker_radius_px": [5, 2]}, "marker_radius_px"),
    (lambda d: {**d, "rim_coverage_min": 1.5}, "rim_coverage_min"),
    (lambda d: {**d, "version": 1, "area_px": [5]}, "area_px"),
    (lambda d: {**d, "saturation_min": "high"}, "saturation_min"),
    (lambda d: {**d, "colours": [{**d["colours"][0], "hue_deg": 400}]}, "hue_deg"),
    (lambda d: {**d, "colours": [{**d["colours"][0], "joints": "pelvis"}]}, "joints"),
    (lambda d: {**d, "colours": [d["colours"][0], d["colours"][0]]}, "colours"),
])
def test_malformed_profiles_name_file_and_field(puppet, tmp_path, edit, field):
    path = tmp_path / "bad.json"
    save_profile(path, default_profile(puppet))
    doc = edit(json.loads(path.read_text()))
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    with pytest.raises(FileFormatError, match="bad.json") as info:
        load_profile(path)
    assert field in str(info.value)


def test_profile_naming_joints_the_puppet_lacks_is_refused(puppet):
    colours = {puppet.joints[i].name: puppet.joints[i].colour_hex for i in puppet.marker_joints}
    colours["tail"] = "#ff0000"
    with pytest.raises(ValueError, match="lacks: tail"):
        MarkerDetector(profile_from_colours(colours), puppet.marker_names)
    colours.pop("tail")
    colours.pop("head")
    with pytest.raises(ValueError, match="no colour for markers head"):
        MarkerDetector(profile_from_colours(colours), puppet.marker_names)


def _shifted_scene(puppet, rng, shift_deg):
    prof = default_profile(puppet)
    centres = grid_centres(len(puppet.marker_joints), rng)
    hues = {j: c.hue_deg + shift_deg for c in prof.colours for j in c.joints}
    cols = [hue_bgr(hues[n], 1.0, 0.9) for n in puppet.marker_names]
    return draw_discs((480, 640), centres, cols), centres, hues


def test_learning_recovers_the_colours_it_was_given(puppet, rng):
    image, centres, hues = _shifted_scene(puppet, rng, 8.0)  # a webcam shifting every hue by 8 degrees
    clicks = {n: centres[m] + rng.uniform(-1.5, 1.5, 2) for m, n in enumerate(puppet.marker_names)}
    learned = learn_profile(image, clicks, base=default_profile(puppet))
    for c in learned.colours:
        assert hue_distance(c.hue_deg, hues[c.joints[0]]) < 1.5, c
    det = MarkerDetector(learned, puppet.marker_names).detect(image)
    assert np.linalg.norm(det.points_px - centres, axis=1).max() < 0.2


def test_learning_refuses_clicks_on_grey_or_outside(puppet, rng):
    image, centres, _ = _shifted_scene(puppet, rng, 0.0)
    with pytest.raises(ValueError, match="no saturated marker pixels"):
        learn_profile(image, {"pelvis": (5.0, 5.0)}, base=default_profile(puppet))
    with pytest.raises(ValueError, match="outside"):
        learn_profile(image, {"pelvis": (5000.0, 5.0)}, base=default_profile(puppet))
    with pytest.raises(ValueError, match="no colour for joint 'tail'"):
        learn_profile(image, {"tail": (5.0, 5.0)}, base=default_profile(puppet))


def test_colours_learn_command(puppet, rng, tmp_path, capsys):
    image, centres, hues = _shifted_scene(puppet, rng, -6.0)
    cv2.imwrite(str(tmp_path / "frame.png"), image)
    (tmp_path / "clicks.json").write_text(json.dumps({n: list(centres[m]) for m, n in enumerate(puppet.marker_names)}))
    out = tmp_path / "learned.json"
    assert main(["colours", "learn", str(tmp_path / "frame.png"), str(tmp_path / "clicks.json"), "-o", str(out)]) == 0
    learned = load_profile(out)
    assert all(hue_distance(c.hue_deg, hues[c.joints[0]]) < 1.5 for c in learned.colours)
    assert load_positions(tmp_path / "clicks.json").keys() == set(puppet.marker_names)
    (tmp_path / "bad.json").write_text(json.dumps({"tail": [1, 2]}))
    assert main(["colours", "learn", str(tmp_path / "frame.png"), str(tmp_path / "bad.json"), "-o", str(out)]) == 2
    assert "tail" in capsys.readouterr().err
