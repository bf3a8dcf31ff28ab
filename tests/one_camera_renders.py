"""Renders of one camera watching a pose move slowly, for the tests of a flipped limb carried on by the tracker
(in the pipeline and through the app's solver)."""

import numpy as np

from puppetcam.model.kinematics import pose_from_angles
from puppetcam.synth.disturb import Degradation, degrade
from puppetcam.synth.motion import key_poses
from puppetcam.synth.problems import look_at, pinhole
from puppetcam.synth.raster import Raster
from puppetcam.synth.render import render_figure


def slow_move(puppet, n, rng, *, span=0.25):
    """(camera, [(image, pose)] * n): a 640x480 camera 0.6 m away and n noise-free renders of a pose moving
    ``span`` of the way between two random key poses over the sequence."""
    camera = pinhole(640, 480, 600.0)
    raster = Raster(camera.K, 640, 480)
    view = look_at(np.array([0.25, 0.06, 0.6]), np.zeros(3))
    _, a, b = key_poses(puppet, rng, 3, scale=0.8)
    out = []
    for k in range(n):
        s = span * k / max(n - 1, 1)
        pose = pose_from_angles(puppet, (1 - s) * a + s * b)
        render_figure(raster, puppet, pose, view, camera)
        out.append((degrade(raster.colour, rng, Degradation(noise_sigma=0.0)), pose))
    return camera, out
