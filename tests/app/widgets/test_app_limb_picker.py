"""The limb picker: every depth choice of every limb drawn, one click sets a limb, any configuration in <= 4
clicks (one per limb); the number keys and the 3D view's cycling stay."""

import numpy as np
import pytest
from PyQt6.QtCore import Qt

from app.widgets.limb_picker import LimbPicker
from app_helpers import make_window, one_camera_packet, show_packet
from puppetcam.solve.flips import LimbFlipper


@pytest.fixture(scope="module")
def live():
    return one_camera_packet()


def _click(qtbot, picker, k, code):
    qtbot.mouseClick(picker, Qt.MouseButton.LeftButton, pos=picker.cell_rect(k, code).center().toPoint())


def test_picker_shows_every_choice_and_a_click_sets_one_limb(qtbot, tmp_path, live):
    puppet, pr, packet = live
    window = make_window(qtbot, tmp_path, start=False)
    show_packet(window, packet)
    picker = window.limb_picker
    flipper = LimbFlipper(puppet, pr.points_px, pr.cameras)
    choices = flipper.choices(packet.fit.result)
    assert picker.names == tuple(c.limb.name for c in choices)
    assert [len(c) for c in picker.configurations] == [c.n_choices for c in choices]
    assert picker.codes == window.view_state.limbs
    before = window.view_state.limbs
    k = next(i for i, c in enumerate(choices) if c.n_choices > 2)
    target = (before[k] + 2) % choices[k].n_choices  # two steps of the cycle away: one click here
    _click(qtbot, picker, k, target)
    after = window.view_state.limbs
    assert after[k] == target and all(after[i] == before[i] for i in range(len(before)) if i != k)
    assert picker.codes == after
    assert choices[k].limb.name in window.messages[-1]
    assert window.capture_key()
    assert np.allclose(window.document.project.timeline[0].pose.R_local, window.live_fit.result.pose.R_local)


def test_any_configuration_in_at_most_one_click_per_limb(qtbot, tmp_path, live):
    puppet, pr, packet = live
    window = make_window(qtbot, tmp_path, start=False)
    show_packet(window, packet)
    flipper = LimbFlipper(puppet, pr.points_px, pr.cameras)
    result = packet.fit.result
    choices = flipper.choices(result)
    # the farthest configuration from the first answer: every limb moved as far round its cycle as it goes
    target = tuple((c.code + c.n_choices // 2) % c.n_choices for c in choices)
    # the configurations the polish keeps (a knee bent backwards is none): aim only at those
    kept = flipper.codes(flipper.configure(result, target))
    clicks = 0
    for k, code in enumerate(kept):
        if window.view_state.limbs[k] != code:
            _click(qtbot, window.limb_picker, k, code)
            clicks += 1
    assert window.view_state.limbs == kept
    assert sum(a != b for a, b in zip(kept, flipper.codes(result))) >= 3
    assert clicks <= 4


def test_number_keys_still_cycle_beside_the_picker(qtbot, tmp_path, live):
    _, _, packet = live
    window = make_window(qtbot, tmp_path, start=False)
    show_packet(window, packet)
    before = window.view_state.limbs
    window.view3d.setFocus()
    qtbot.keyClick(window.view3d, Qt.Key.Key_1)
    assert window.view_state.limbs[0] != before[0]
    assert window.limb_picker.codes == window.view_state.limbs


def test_picker_alone(qtbot):
    picker = LimbPicker()
    qtbot.addWidget(picker)
    seen = []
    picker.picked.connect(lambda k, c: seen.append((k, c)))
    arm = [np.array([[0, 0, 1.0], [0.05, 0, 1.0 + s * 0.03], [0.1, 0, 1.0]]) for s in (-1, 1)]
    picker.set_choices(["left arm"], [arm], [0])
    picker.resize(400, 100)
    picker.grab()  # paints
    _click(qtbot, picker, 0, 0)  # the current one: nothing to do
    _click(qtbot, picker, 0, 1)
    assert seen == [(0, 1)]
    assert picker.cell_at(picker.cell_rect(0, 3).center()) is None  # no fourth choice here
    with pytest.raises(ValueError, match="one entry per limb"):
        picker.set_choices(["left arm"], [], [0])
    picker.set_choices()
    picker.grab()


def test_packets_redraw_the_picker_at_most_every_interval_and_the_last_one_is_drawn(qtbot, tmp_path, live, monkeypatch):
    from app import limb_flips

    _, _, packet = live
    clock = [1000.0]  # the module's clock, so that a busy machine cannot stretch the burst past the interval
    monkeypatch.setattr(limb_flips.time, "monotonic", lambda: clock[0])
    window = make_window(qtbot, tmp_path, start=False)
    show_packet(window, packet)  # drawn at once
    drawn = []
    real = window.limb_picker.set_choices
    monkeypatch.setattr(window.limb_picker, "set_choices", lambda *a: (drawn.append(a), real(*a)))
    for _ in range(5):  # a burst of packets within one interval: none drawn now ...
        clock[0] += limb_flips.PICKER_INTERVAL_S / 10
        window.flips.sync(window.view_state.limbs, throttle=True)
    assert drawn == []
    # ... and the last one drawn once the interval is over (the timer runs on real time)
    qtbot.waitUntil(lambda: len(drawn) == 1, timeout=10000)
    clock[0] += limb_flips.PICKER_INTERVAL_S / 10
    window.flips.sync(window.view_state.limbs, throttle=True)  # drawn just now: this one waits again
    assert len(drawn) == 1
    window.flips.sync()  # a click or a key: at once
    assert len(drawn) == 2
