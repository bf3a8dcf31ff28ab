"""The tracker expects each marker at its own physical radius (puppet format version 2)."""

import numpy as np

from puppetcam.markers import MarkerDetector, default_profile
from puppetcam.pipeline import Tracker
from puppetcam.synth.scenarios import get_scenario, render_scenario


def test_the_tracker_expects_each_marker_at_its_own_radius(puppet):
    small = {"l_wrist": 0.005, "r_wrist": 0.005, "l_ankle": 0.005, "r_ankle": 0.005}
    p = puppet.with_marker_radii(small).with_marker_radii({"head": 0.011})
    cams, stream = render_scenario(p, get_scenario("baseline", marker_radius_m=None), 30, seed=71)
    frames = list(stream)
    seen = np.array([t.radius_px for t in frames[0].truths])  # drawn at the puppet's radii
    wrist, pelvis = p.marker_names.index("l_wrist"), p.marker_names.index("pelvis")
    assert np.all(seen[:, wrist] < 0.8 * seen[:, pelvis])
    detectors = [MarkerDetector(default_profile(p), p.marker_names) for _ in cams]  # one each, to spy on
    tracker = Tracker(p, [c.intrinsics for c in cams], detectors,
                      adapt_colours=False)  # (new colours would replace the detectors spied on)
    asked = []
    for c, d in enumerate(tracker.detectors):
        original = d.detect

        def spy(image, _original=original, _c=c, **kw):
            if "expected_radius_px" in kw:
                asked.append((n, _c, np.asarray(kw["expected_radius_px"], dtype=float)))
            return _original(image, **kw)
        d.detect = spy
    for n, frame in enumerate(frames):
        fit = tracker.step(list(frame.images), index=n)
        assert not fit.failed, (n, fit.reason)
    assert abs(tracker.marker_radius_m - 0.008) < 0.0012  # the median marker's size, learned from the images
    assert asked, "the tracker never passed an expected radius"
    n, c, expected = asked[-1]
    depth = frames[n - 1].truths[c].markers_cam[:, 2]  # predicted from the last frame's fit: its depths
    ratio = expected * depth / (expected[pelvis] * depth[pelvis])
    assert abs(ratio[wrist] - 0.625) < 0.03 and abs(ratio[p.marker_names.index("head")] - 1.375) < 0.05, ratio
