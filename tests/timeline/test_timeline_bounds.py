"""Keys at absurd times or hinge angles are refused when made, and sampling that would need absurd memory is refused
before anything is allocated."""

import math

import numpy as np
import pytest

from puppetcam import FileFormatError
from puppetcam.project import Project, load_project, save_project
from puppetcam.timeline import (MAX_HINGE_RAD, MAX_SAMPLES, MAX_TIME_S, MoveKeys, ScaleRange, Timeline,
                                UndoStack)
from timeline_helpers import random_key, random_timeline


def _hinge(puppet, value):
    return np.array([value if j.dof == "hinge" else 0.0 for j in puppet.joints])


@pytest.mark.parametrize("time_s", [1e9, MAX_TIME_S * (1 + 1e-12), math.inf, math.nan, -1e-9])
def test_a_key_beyond_the_time_bound_is_refused_with_the_bound(puppet, rng, time_s):
    key = random_key(puppet, rng, 1.0)
    with pytest.raises(ValueError, match=r"time_s must be a number of seconds from 0 to 1e\+06 \(about 11.6 days\)"):
        key.replace(time_s=time_s)


def test_keys_at_the_bounds_are_kept(puppet, rng):
    key = random_key(puppet, rng, 1.0).replace(time_s=MAX_TIME_S, hinge_rad=_hinge(puppet, -MAX_HINGE_RAD))
    assert key.time_s == MAX_TIME_S and np.min(key.hinge_rad) == -MAX_HINGE_RAD
    assert key.replace(time_s=np.float32(2.5)).time_s == 2.5 and key.replace(time_s=np.int64(3)).time_s == 3.0


@pytest.mark.parametrize("angle", [1e300, -1e300, MAX_HINGE_RAD * 1.001, math.inf, math.nan])
def test_a_hinge_angle_beyond_the_bound_is_refused_naming_the_joint(puppet, rng, angle):
    key = random_key(puppet, rng, 1.0)
    first_hinge = next(i for i, j in enumerate(puppet.joints) if j.dof == "hinge")
    problem = rf"hinge_rad must be finite angles of at most 1e\+06 rad.*joint {first_hinge} "
    with pytest.raises(ValueError, match=problem):
        key.replace(hinge_rad=_hinge(puppet, angle))


def test_moving_a_key_past_the_bound_is_refused_and_changes_nothing(puppet, rng):
    tl = random_timeline(puppet, rng)
    before = tl.keys
    stack = UndoStack(tl)
    with pytest.raises(ValueError, match="time_s"):
        stack.push(MoveKeys([1], [1e9]))
    with pytest.raises(ValueError, match="time_s"):
        stack.push(ScaleRange(0.0, 3.0, 1e9))
    assert tl.same_keys(before)


@pytest.mark.parametrize("fps, start_s, end_s", [(30.0, None, None), (1e6, None, None), (30.0, 0.0, 1e300),
                                                 (1e300, None, None)])
def test_sampling_that_would_need_absurd_memory_is_refused_with_the_count(puppet, rng, fps, start_s, end_s):
    far = Timeline(puppet, [random_key(puppet, rng, 0.0), random_key(puppet, rng, MAX_TIME_S)]) \
        if end_s is None else random_timeline(puppet, rng)
    with pytest.raises(ValueError, match=f"samples of the animation; at most {MAX_SAMPLES:,} are evaluated") as info:
        far.sample(fps, start_s=start_s, end_s=end_s)
    assert "would be" in str(info.value) and "fps" in str(info.value)


def test_sampling_at_the_bound_works_and_one_more_is_refused(puppet, rng):
    tl = Timeline(puppet, [random_key(puppet, rng, 0.0), random_key(puppet, rng, 1.0)])
    assert len(tl.sample_times(MAX_SAMPLES - 1)) == MAX_SAMPLES
    with pytest.raises(ValueError, match=f"{MAX_SAMPLES + 1:,} samples"):
        tl.sample_times(MAX_SAMPLES)
    with pytest.raises(ValueError, match="evaluating these times"):
        tl.evaluate(np.zeros(MAX_SAMPLES + 1))


@pytest.mark.parametrize("name, value", [("start_s", math.inf), ("end_s", math.nan), ("end_s", "2"),
                                         ("start_s", -math.inf)])
def test_a_sampling_range_that_is_not_finite_is_refused_by_name(puppet, rng, name, value):
    with pytest.raises(ValueError, match=f"{name} must be a finite number of seconds"):
        random_timeline(puppet, rng).sample_times(30.0, **{name: value})


def test_a_project_file_with_a_key_at_an_absurd_time_is_refused_naming_the_field(tmp_path, puppet, rng):
    path = tmp_path / "far.puppetcam"
    save_project(path, Project.for_puppet(puppet, timeline=random_timeline(puppet, rng)))
    text = path.read_text()
    assert text.count('"time_s": 3.0') == 1
    path.write_text(text.replace('"time_s": 3.0', '"time_s": 1e9'))
    with pytest.raises(FileFormatError) as info:
        load_project(path)
    assert str(path) in str(info.value) and "time_s" in str(info.value) and "1e+06" in str(info.value)
