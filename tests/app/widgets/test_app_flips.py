"""Flipping a limb of the live one-camera fit in the 3D view: a click on the limb or its key cycles it, the other
limbs stay, the view state holds the configuration, Capture keys the flipped pose."""

import numpy as np
import pytest
from PyQt6.QtCore import QPointF, Qt

from app.view_state import ViewState
from app_helpers import make_window, one_camera_packet, show_packet
from puppetcam.model import Skeleton
from puppetcam.solve.flips import LimbFlipper


@pytest.fixture(scope="module")
def live():
    return one_camera_packet()


def _left_forearm_point(view):
    px = view.project_points(view.live)
    i = view.project.puppet.index("l_wrist")
    return QPointF(*(0.5 * (px[i] + px[view.parents[i]])))


def test_view_state_limbs_are_evented_and_checked():
    state = ViewState()
    seen = []
    state.subscribe(seen.append)
    state.limbs = (0, 1, 0, 2)
    assert seen[-1].attribute == "limbs" and state.limbs == (0, 1, 0, 2)
    for bad in ((-1,), (True,), ("1",)):
        with pytest.raises(ValueError, match="limbs"):
            state.limbs = bad


def test_clicking_a_limb_cycles_it_and_capture_keys_the_flip(qtbot, tmp_path, live):
    puppet, pr, packet = live
    window = make_window(qtbot, tmp_path, start=False)
    show_packet(window, packet)
    flipper = LimbFlipper(puppet, pr.points_px, pr.cameras)
    before = window.view_state.limbs
    assert before == flipper.codes(packet.fit.result)
    view = window.view3d
    view.resize(400, 400)
    view.frame(view.live)
    at = _left_forearm_point(view)
    assert view.limb_at(at) == 0
    qtbot.mouseClick(view, Qt.MouseButton.LeftButton, pos=at.toPoint())
    after = window.view_state.limbs
    assert after[0] != before[0] and after[1:] == before[1:]
    assert "left arm" in window.messages[-1]
    skel = Skeleton(puppet)
    flipped = window.live_fit.result
    moved = np.linalg.norm(skel.marker_positions(flipped.pose.R_local)
                           - skel.marker_positions(packet.fit.result.pose.R_local), axis=1)
    assert moved[list(flipper.limbs[0].markers)].max() > 0.02 * puppet.height_m
    assert moved[list(flipper.limbs[2].markers)].max() < 0.01 * puppet.height_m
    assert window.capture_key()
    key = window.document.project.timeline[0]
    assert np.allclose(key.pose.R_local, flipped.pose.R_local, atol=1e-6)
    window.document.undo.undo()
    assert len(window.document.project.timeline) == 0


def test_number_keys_cycle_a_limb_and_shift_goes_back(qtbot, tmp_path, live):
    puppet, _, packet = live
    window = make_window(qtbot, tmp_path, start=False)
    show_packet(window, packet)
    before = window.view_state.limbs
    window.view3d.setFocus()
    qtbot.keyClick(window.view3d, Qt.Key.Key_3)
    once = window.view_state.limbs
    assert once[2] != before[2] and once[:2] == before[:2] and once[3] == before[3]
    qtbot.keyClick(window.view3d, Qt.Key.Key_3, Qt.KeyboardModifier.ShiftModifier)
    assert window.view_state.limbs == before
    window.actions["flip_2"].trigger()  # the window's Ctrl+2
    assert window.view_state.limbs[1] != before[1]
    assert window.actions["flip_2"].shortcut().toString() == "Ctrl+2"
    assert window.capture_key()


def test_setting_the_view_state_flips_the_live_pose(qtbot, tmp_path, live):
    _, _, packet = live
    window = make_window(qtbot, tmp_path, start=False)
    show_packet(window, packet)
    codes = list(window.view_state.limbs)
    codes[3] = (codes[3] + 1) % 2
    window.view_state.limbs = tuple(codes)
    assert window.live_fit.result.method == "flip"
    assert window.view_state.limbs[3] == codes[3]
