"""The timeline widget on a bare timeline: scrub, drag a key to retime (one undoable MoveKeys), delete, modes."""

import math

import pytest
from PyQt6.QtCore import Qt
from PyQt6.QtGui import QUndoStack

from app import undo
from app.widgets.timeline_widget import TimelineWidget
from app_helpers import mouse, wheel
from puppetcam.model import default_puppet, rest_pose
from puppetcam.timeline import InsertKeys, ReplaceKey, Timeline, keyframe_from_pose


@pytest.fixture
def bench(qtbot):
    puppet = default_puppet()
    tl = Timeline(puppet, [keyframe_from_pose(t, rest_pose(puppet)) for t in (0.0, 1.0, 2.0)])
    stack = QUndoStack()
    widget = TimelineWidget(tl, lambda c: undo.push(stack, tl, c), fps=30.0)
    qtbot.addWidget(widget)
    widget.resize(800, 100)
    widget.view_start, widget.view_span = 0.0, 4.0
    widget.show()
    return widget, tl, stack


def test_click_scrubs_the_playhead_and_tells_the_listeners(qtbot, bench):
    widget, tl, stack = bench
    seen = []
    widget.playhead_moved.connect(seen.append)
    x = widget.x_of(1.5)
    mouse(widget, "press", x, 50)
    mouse(widget, "move", widget.x_of(2.5), 50)
    mouse(widget, "release", widget.x_of(2.5), 50)
    assert seen[0] == pytest.approx(1.5, abs=1 / 30)
    assert widget.playhead == pytest.approx(2.5, abs=1 / 30)
    assert len(tl) == 3 and stack.count() == 0  # scrubbing edits nothing


def test_dragging_a_key_retimes_it_with_one_undoable_command(qtbot, bench):
    widget, tl, stack = bench
    before = tl.keys
    x0 = widget.x_of(1.0)
    mouse(widget, "press", x0, 50)
    assert widget.selected == {1.0}
    for t in (1.1, 1.3, 1.5):
        mouse(widget, "move", widget.x_of(t), 50)
        assert list(tl.times) == [0.0, 1.0, 2.0]  # untouched while dragging
    mouse(widget, "release", widget.x_of(1.5), 50)
    assert list(tl.times) == pytest.approx([0.0, 1.5, 2.0], abs=1e-9)
    assert stack.count() == 1 and stack.text(0).startswith("move key")
    assert widget.selected == {tl.times[1]}
    stack.undo()
    assert tl.same_keys(before)
    stack.redo()
    assert tl.times[1] == pytest.approx(1.5)


def test_a_drag_onto_another_key_is_refused_with_a_message(qtbot, bench):
    widget, tl, stack = bench
    messages = []
    widget.message.connect(messages.append)
    mouse(widget, "press", widget.x_of(1.0), 50)
    mouse(widget, "move", widget.x_of(2.0), 50)
    mouse(widget, "release", widget.x_of(2.0), 50)
    assert list(tl.times) == [0.0, 1.0, 2.0] and stack.count() == 0
    assert messages and "two keys" in messages[0]


def test_shift_click_selects_several_keys_and_delete_removes_them(qtbot, bench):
    widget, tl, stack = bench
    from PyQt6.QtCore import Qt
    mouse(widget, "press", widget.x_of(0.0) + 1, 50)
    mouse(widget, "release", widget.x_of(0.0) + 1, 50)
    mouse(widget, "press", widget.x_of(2.0), 50, modifiers=Qt.KeyboardModifier.ShiftModifier)
    mouse(widget, "release", widget.x_of(2.0), 50, modifiers=Qt.KeyboardModifier.ShiftModifier)
    assert widget.selected == {0.0, 2.0}
    qtbot.keyClick(widget, Qt.Key.Key_Delete)
    assert list(tl.times) == [1.0]
    stack.undo()
    assert len(tl) == 3


def test_interpolation_mode_change_is_undoable(qtbot, bench):
    widget, tl, stack = bench
    widget.select([1.0])
    widget.set_interpolation("stepped")
    assert tl[1].interpolation == "stepped" and tl[0].interpolation == "smooth"
    stack.undo()
    assert tl[1].interpolation == "smooth"


def test_previous_next_key_and_ruler_zoom(qtbot, bench):
    widget, tl, stack = bench
    widget.set_playhead(0.5)
    widget.jump_key(+1)
    assert widget.playhead == 1.0
    widget.jump_key(+1)
    widget.jump_key(+1)
    assert widget.playhead == 2.0
    widget.jump_key(-1)
    assert widget.playhead == 1.0
    span = widget.view_span
    t_under = widget.t_of(400)
    wheel(widget, 400, 50, steps=1)
    assert widget.view_span < span
    assert widget.t_of(400) == pytest.approx(t_under)  # zoom about the cursor


def test_playback_advances_and_loops_over_the_keys(qtbot, bench):
    widget, tl, stack = bench
    widget.set_playhead(1.9)
    widget.set_playing(True)
    qtbot.waitUntil(lambda: widget.playhead < 1.0, timeout=3000)  # went past 2.0 and looped to the start
    widget.set_playing(False)
    assert not widget.playing and math.isfinite(widget.playhead)


def test_an_insert_from_elsewhere_repaints_and_keeps_selection_valid(qtbot, bench):
    widget, tl, stack = bench
    widget.select([2.0])
    undo.push(stack, tl, InsertKeys(keyframe_from_pose(3.0, rest_pose(tl.puppet))))
    assert widget.selected_indices() == [2]
    stack.undo()
    stack.undo()  # nothing more on the stack: a no-op in Qt
    assert len(tl) == 3


def test_ctrl_drag_stretches_the_selection_about_its_first_key_with_one_command(qtbot, bench):
    widget, tl, stack = bench
    tl_before = tl.keys
    mouse(widget, "press", widget.x_of(0.0), 50)
    mouse(widget, "press", widget.x_of(1.0), 50, modifiers=Qt.KeyboardModifier.ShiftModifier)
    mouse(widget, "release", widget.x_of(1.0), 50)
    assert widget.selected == {0.0, 1.0}
    ctrl = Qt.KeyboardModifier.ControlModifier
    mouse(widget, "press", widget.x_of(1.0), 50, modifiers=ctrl)
    mouse(widget, "move", widget.x_of(1.5), 50, modifiers=ctrl)
    assert list(tl.times) == [0.0, 1.0, 2.0]  # untouched while dragging
    assert widget._shown_time(2.0) == pytest.approx(2.5, abs=1 / 30)  # the key after the span is shown moving
    mouse(widget, "release", widget.x_of(1.5), 50, modifiers=ctrl)
    # the span 0-1 s became 0-1.5 s; the key after it keeps its distance from the span's end
    assert list(tl.times) == pytest.approx([0.0, 1.5, 2.5], abs=1e-9)
    assert stack.count() == 1 and stack.text(0).startswith("scale")
    assert widget.selected == {0.0, tl.times[1]}  # the selection follows the scaled keys
    stack.undo()
    assert tl.same_keys(tl_before)


def test_scale_selected_squeezes_and_needs_two_keys(qtbot, bench):
    widget, tl, stack = bench
    said = []
    widget.message.connect(said.append)
    widget.select([2.0])
    assert not widget.scale_selected(0.5)
    assert "two keys" in said[-1] and stack.count() == 0
    widget.select([1.0, 2.0])
    assert widget.scale_selected(0.5)
    assert list(tl.times) == pytest.approx([0.0, 1.0, 1.5])
    widget.select([0.0, 1.0, 1.5])
    assert widget.scale_selected(1e-6)  # clamped: the keys never collapse onto each other
    assert len(tl) == 3 and tl.times[1] == pytest.approx(0.05) and tl.times[2] == pytest.approx(0.075)


def test_a_key_with_a_review_note_is_flagged_and_can_be_marked_reviewed(qtbot, bench):
    widget, tl, stack = bench
    widget.select([1.0])
    plain = widget.grab().toImage()
    undo.push(stack, tl, ReplaceKey(1, tl[1].replace(review="markers missing in cam1: l_wrist")))
    flagged = widget.grab().toImage()
    assert flagged != plain  # the orange flag is drawn
    assert "review: markers missing in cam1" in widget.describe_key(1)
    assert "RMS" not in widget.describe_key(0) and "hand-made" in widget.describe_key(0)
    assert widget.mark_reviewed() == 1
    assert tl[1].review == "" and widget.grab().toImage() == plain
    stack.undo()
    assert tl[1].review.startswith("markers missing")
