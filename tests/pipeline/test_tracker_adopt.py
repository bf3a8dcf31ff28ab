"""A flip chosen in a live one-camera view stays chosen while the pose moves: the tracker warm-starts from it."""

import numpy as np
import pytest

from puppetcam.markers import MarkerDetector, default_profile
from puppetcam.model import Skeleton
from puppetcam.pipeline import Tracker
from puppetcam.solve.flips import LimbFlipper
from puppetcam.synth.problems import pinhole

from one_camera_renders import slow_move


def test_adopted_flip_is_kept_over_twenty_frames(puppet):
    rng = np.random.default_rng(5)
    camera, frames = slow_move(puppet, 21, rng)
    tracker = Tracker(puppet, [camera], MarkerDetector(default_profile(puppet), puppet.marker_names))
    first = tracker.step([frames[0][0]])
    assert first.result
    flipper = LimbFlipper(puppet, first.points_px, [camera])
    k = next(k for k, c in enumerate(flipper.choices(first.result)) if c.n_choices > 1)
    limb = flipper.limbs[k]
    flipped = flipper.flip(first.result, k)
    assert flipped and flipper.codes(flipped)[k] != flipper.codes(first.result)[k]
    tracker.adopt(flipped)
    skel = Skeleton(puppet)
    rows = list(limb.markers)
    kept = 0
    for image, _ in frames[1:]:
        fit = tracker.step([image])
        assert fit.result
        # the same limb configuration as the adopted flip, not the solver's own first answer: the flipped limb's
        # markers stay near where the flip put them (the pose moves little) and far from where the first one had them
        P = skel.marker_positions(fit.result.pose.R_local)[rows]
        near_flip = np.linalg.norm(P - skel.marker_positions(flipped.pose.R_local)[rows], axis=1).max()
        near_first = np.linalg.norm(P - skel.marker_positions(first.result.pose.R_local)[rows], axis=1).max()
        kept += near_flip < near_first
    assert kept == 20


def test_adopt_checks_its_argument(puppet):
    tracker = Tracker(puppet, [pinhole()], MarkerDetector(default_profile(puppet), puppet.marker_names))
    with pytest.raises(ValueError, match="SolveResult"):
        tracker.adopt("pose")
