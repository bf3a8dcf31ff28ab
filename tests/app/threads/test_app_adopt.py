"""The solver (in the worker thread here; the process passes the same messages) tracks on from an adopted flip,
reports each fit's limb configuration, and the window keeps showing a flip until a frame solved from it arrives."""

import math
from dataclasses import replace

import numpy as np

from app.threads.capture_worker import Packet
from app.threads.solver_process import LocalSolver, fit_limb_codes
from app_helpers import make_window
from one_camera_renders import slow_move
from puppetcam.capture import CameraStatus
from puppetcam.markers import default_profile
from puppetcam.solve.flips import LimbFlipper


def _images(puppet, n):
    camera, frames = slow_move(puppet, n, np.random.default_rng(5), span=0.1)
    return camera, [image for image, _ in frames]


def test_local_solver_adopts_and_reports_limb_codes(puppet):
    camera, images = _images(puppet, 6)
    solver = LocalSolver(puppet, [camera], default_profile(puppet), ("cam0",), {})
    fit, _ = solver.step([images[0]], 0, 0.0)
    assert solver.limb_codes == fit_limb_codes(puppet, fit, [camera]) and len(solver.limb_codes) == 4
    flipper = LimbFlipper(puppet, fit.points_px, [camera])
    k = next(k for k, c in enumerate(flipper.choices(fit.result)) if c.n_choices > 1)
    flipped = flipper.flip(fit.result, k)
    solver.adopt(flipped)
    for i, image in enumerate(images[1:], start=1):
        solver.step([image], i, i / 30)
        assert solver.limb_codes[k] == flipper.codes(flipped)[k]


def test_the_window_keeps_a_flip_until_the_tracker_follows(qtbot, tmp_path, puppet):
    camera, images = _images(puppet, 2)
    solver = LocalSolver(puppet, [camera], default_profile(puppet), ("cam0",), {})
    fit, _ = solver.step([images[0]], 0, 0.0)
    status = (CameraStatus("cam0", "ok", "", 1, 0, 0, 0),)
    window = make_window(qtbot, tmp_path, start=False)

    class Worker:  # stands in for the capture worker: counts adoptions, hands over one packet
        fps, adopted = math.nan, []

        def adopt(self, result):
            self.adopted.append(result)
            return len(self.adopted)

        def take_latest(self):
            return self.packet

        def set_display_sizes(self, sizes):
            pass

    worker = window.worker = Worker()
    worker.packet = Packet(0, 0.0, (None,), fit, status, math.nan, (camera,), ("cam0",), 0, (images[0],), 0,
                           solver.limb_codes)
    window._on_frame()
    before = window.view_state.limbs
    assert before == solver.limb_codes
    flipped = window.flip_limb(0)
    assert worker.adopted == [flipped] and window.view_state.limbs[0] != before[0]
    worker.packet = replace(worker.packet, index=1)  # solved before the tracker had the flip: stale
    window._on_frame()
    assert window.live_fit.result is flipped and window.view_state.limbs[0] != before[0]
    solver.adopt(flipped)
    fit2, _ = solver.step([images[1]], 1, 1 / 30)
    worker.packet = replace(worker.packet, index=2, fit=fit2, adopted=1, limbs=solver.limb_codes)
    window._on_frame()
    assert window.live_fit is fit2 and window.view_state.limbs[0] == LimbFlipper(
        puppet, fit.points_px, [camera]).codes(flipped)[0]
    window.worker = None
