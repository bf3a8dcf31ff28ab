import numpy as np
import pytest

from puppetcam.synth.problems import random_pose
from puppetcam.timeline import (DeleteKeys, InsertKeys, MoveKeys, ReplaceKey, ReplacePose, ScaleRange,
                                SetInterpolation, Timeline, UndoStack)
from timeline_helpers import random_key, random_timeline


def _commands(puppet, rng):
    return {
        "insert": lambda: InsertKeys(random_key(puppet, rng, 0.75)),
        "insert_many": lambda: InsertKeys([random_key(puppet, rng, t) for t in (3.5, 4.0, 4.5)]),
        "delete": lambda: DeleteKeys([1, 3]),
        "move": lambda: MoveKeys(2, 1.9),
        "move_past_neighbours": lambda: MoveKeys([0, 4], [3.3, 0.1]),
        "scale": lambda: ScaleRange(0.5, 2.0, 1.5),
        "squeeze": lambda: ScaleRange(0.0, 3.0, 0.25),
        "replace_key": lambda: ReplaceKey(1, random_key(puppet, rng, 0.6, "stepped")),
        "replace_pose": lambda: ReplacePose(3, random_pose(puppet, rng)),
        "replace_pose_and_root": lambda: ReplacePose(3, random_pose(puppet, rng), R_world_from_root=np.eye(3),
                                                     t_world_from_root=[1.0, 2.0, 3.0], rms_px=0.5),
        "interpolation": lambda: SetInterpolation([0, 2, 4], "stepped"),
    }


@pytest.mark.parametrize("name", list(_commands(None, None)))
def test_undo_and_redo_restore_the_exact_document(puppet, rng, name):
    tl = random_timeline(puppet, rng)
    before = tl.keys
    stack = UndoStack(tl)
    stack.push(_commands(puppet, rng)[name]())
    after = tl.keys
    assert not tl.same_keys(before)
    times = tl.times
    assert np.all(np.diff(times) > 0)
    stack.undo()
    assert tl.same_keys(before) and not stack.can_undo and stack.can_redo
    stack.redo()
    assert tl.same_keys(after)
    stack.undo()
    assert tl.same_keys(before)


def test_a_chain_of_edits_undoes_back_to_the_start(puppet, rng):
    tl = random_timeline(puppet, rng)
    history = [tl.keys]
    stack = UndoStack(tl)
    for make in _commands(puppet, rng).values():
        stack.push(make())
        history.append(tl.keys)
    for state in reversed(history[:-1]):
        stack.undo()
        assert tl.same_keys(state)
    for state in history[1:]:
        stack.redo()
        assert tl.same_keys(state)


def test_retime_keeps_poses(puppet, rng):
    tl = random_timeline(puppet, rng)
    key = tl[2]
    UndoStack(tl).push(MoveKeys(2, 2.6))
    i = tl.index_at(2.6)
    assert i == 3  # moved past the key at 2.0
    moved = tl[i]
    assert np.array_equal(moved.q_wxyz, key.q_wxyz) and np.array_equal(moved.root_t_m, key.root_t_m)
    pose, R, t = tl.pose_at(2.6)
    assert np.allclose(pose.R_local, key.pose.R_local, atol=1e-15)


def test_scale_range_stretches_and_ripples(puppet, rng):
    tl = random_timeline(puppet, rng, times=(0.0, 1.0, 2.0, 3.0, 4.0))
    old = tl.keys
    UndoStack(tl).push(ScaleRange(1.0, 2.0, 2.0))
    assert np.allclose(tl.times, [0.0, 1.0, 3.0, 4.0, 5.0])
    for a, b in zip(old, tl.keys):
        assert np.array_equal(a.q_wxyz, b.q_wxyz)


def test_failed_edits_change_nothing(puppet, rng):
    tl = random_timeline(puppet, rng)
    before = tl.keys
    seen = []
    tl.subscribe(seen.append)
    stack = UndoStack(tl)
    for bad in (lambda: InsertKeys(random_key(puppet, rng, 0.5)),  # a key is already there
                lambda: MoveKeys(0, 0.5),  # onto another key
                lambda: DeleteKeys([9]),
                lambda: ScaleRange(5.0, 6.0, 2.0),  # no key in range
                lambda: InsertKeys([random_key(puppet, rng, 7.0), random_key(puppet, rng, 7.0)])):
        with pytest.raises(ValueError):
            stack.push(bad())
    assert tl.same_keys(before) and not stack.can_undo and seen == []
    with pytest.raises(ValueError, match="interpolation|mode"):
        SetInterpolation([0], "bouncy")
    with pytest.raises(ValueError, match="factor"):
        ScaleRange(0.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="nothing to undo"):
        stack.undo()


def test_observers_hear_every_change(puppet, rng):
    tl = random_timeline(puppet, rng)
    seen = []
    unsubscribe = tl.subscribe(seen.append)
    stack = UndoStack(tl)
    stack.push(MoveKeys(1, 0.7))
    stack.push(DeleteKeys([0]))
    stack.undo()
    assert [(c.kind, c.undo) for c in seen] == [("move", False), ("delete", False), ("delete", True)]
    assert seen[0].removed_times == (0.5,) and seen[0].added_times == (0.7,)
    assert seen[2].added_times == (0.0,)
    unsubscribe()
    stack.redo()
    assert len(seen) == 3


def test_keys_for_the_wrong_puppet_are_refused(puppet, rng):
    key = random_key(puppet, rng, 0.0)
    short = key.replace(q_wxyz=key.q_wxyz[:3], hinge_rad=key.hinge_rad[:3], joint_std_deg=key.joint_std_deg[:3])
    with pytest.raises(ValueError, match="joints"):
        Timeline(puppet, [short])
    with pytest.raises(ValueError, match="time_s"):
        key.replace(time_s=-1.0)
    with pytest.raises(ValueError, match="unit quaternions"):
        key.replace(q_wxyz=key.q_wxyz * 2)
