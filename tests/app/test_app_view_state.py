"""The view state (playhead, selection, loop, picked hypothesis) is a plain evented object; the timeline widget and the window follow
it whoever changes it."""

import pytest

from app.view_state import ViewChange, ViewState


def test_changes_are_sent_once_and_bad_values_refused():
    state = ViewState()
    seen = []
    stop = state.subscribe(seen.append)
    state.playhead = 1.5
    state.playhead = 1.5  # no change, no event
    state.selected = [1.0, 2.0]
    state.loop = False
    assert seen == [ViewChange("playhead", 0.0, 1.5), ViewChange("selected", frozenset(), frozenset({1.0, 2.0})),
                    ViewChange("loop", True, False)]
    for bad in (-1.0, float("nan"), "1"):
        with pytest.raises(ValueError, match="playhead"):
            state.playhead = bad
    with pytest.raises(ValueError, match="selected"):
        state.selected = [float("inf")]
    state.hypothesis = 2
    assert seen[-1] == ViewChange("hypothesis", 0, 2)
    for bad in (-1, 1.5, True, "2"):
        with pytest.raises(ValueError, match="hypothesis"):
            state.hypothesis = bad
    del seen[-1]
    stop()
    state.playhead = 3.0
    assert len(seen) == 3 and state.playhead == 3.0 and state.selected == {1.0, 2.0}


def test_the_window_and_its_timeline_follow_the_view_state(qtbot, tmp_path):
    from app_helpers import make_window
    from puppetcam.model import rest_pose
    from puppetcam.timeline import InsertKeys, keyframe_from_pose

    window = make_window(qtbot, tmp_path, start=False)
    puppet = window.document.project.puppet
    for t in (0.0, 2.0):
        window.document.push(InsertKeys(keyframe_from_pose(t, rest_pose(puppet))))
    moved, selections, times = [], [], []
    window.timeline.playhead_moved.connect(moved.append)
    window.timeline.selection_changed.connect(lambda: selections.append(window.timeline.selected))
    window.view3d.set_time = times.append  # what the 3D view is told
    window.view_state.playhead = 1.25  # not through the widget
    assert window.timeline.playhead == 1.25 and moved == [1.25] and times == [1.25]
    window.view_state.selected = {2.0}
    assert window.timeline.selected_indices() == [1] and selections == [frozenset({2.0})]
    window.timeline.set_playhead(0.5)  # through the widget: the same state, the same events
    assert window.view_state.playhead == 0.5 and times == [1.25, 0.5]


def test_the_shots_are_evented_and_checked():
    import numpy as np

    from puppetcam.model import default_intrinsics
    from puppetcam.shots import Shot, ShotSet
    state = ViewState()
    seen = []
    state.subscribe(seen.append)
    one = ShotSet((Shot(np.zeros((15, 2)), "cam0", default_intrinsics(640, 480)),))
    state.shots = one
    state.shots = one  # the same set: no event
    state.shots = None
    assert seen == [ViewChange("shots", None, one), ViewChange("shots", one, None)]
    with pytest.raises(ValueError, match="shots must be a ShotSet"):
        state.shots = [one[0]]
