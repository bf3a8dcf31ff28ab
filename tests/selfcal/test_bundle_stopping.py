"""The bundle adjustment's stop in noise units: it stops a crawl early, and where it stops the estimates lie well
within their standard deviations of the fully converged ones."""

import numpy as np

from puppetcam.model import default_intrinsics, default_puppet
from puppetcam.selfcal import PuppetCalibrator
from puppetcam.selfcal.bundle import BundleSettings
from puppetcam.selfcal.start import initial_frames
from puppetcam.synth.selfcal import selfcal_session

BASE = default_puppet()


def test_the_noise_stop_ends_a_crawl_within_a_fraction_of_a_standard_deviation():
    # seed 22: a session whose full fit crawls (100 iterations to the relative tolerance)
    s = selfcal_session(BASE, np.random.default_rng(22), frame_sets=20, cameras=2)
    cal = PuppetCalibrator(BASE, [default_intrinsics(c.width, c.height) for c in s.cameras])
    for p in s.points:
        cal.add(p)
    usable = [f for f, st in enumerate(cal._starts) if st is not None]
    start = cal._shared_start(usable)
    frames = [initial_frames(*cal._starts[f], start.R_rig, start.t_rig) for f in usable]
    full_settings = BundleSettings(noise_tolerance=None, tolerance=1e-12, max_iterations=400)
    full, _, full_out = cal._bundle(usable, full_settings).adjust(start, frames, start=start)
    noise, _, noise_out = cal._bundle(usable, BundleSettings()).adjust(start, frames, start=start)

    assert noise_out.message == "converged within the noise"
    assert noise_out.iterations < 0.6 * full_out.iterations, (noise_out.iterations, full_out.iterations)
    # the cost above the converged one is sigma^2 times the squared Mahalanobis distance: 0.1 sigma^2 at most
    assert 0 <= noise_out.cost - full_out.cost < 0.1 * full_out.sigma_px ** 2
    std = np.sqrt(np.diag(full_out.cov_shared))
    lay = cal.layout
    bones = np.abs(noise.lengths - full.lengths) / std[lay.slices["bones"]]
    focal_cols = [lay.slices["intrinsics"].start + lay.n_intrinsic_per_camera * c for c in range(2)]
    focal = np.abs(noise.focal - full.focal) / std[focal_cols]
    assert bones.max() < 0.3 and focal.max() < 0.3, (bones, focal)
