"""The keyframe timeline: keys of a puppet's animation, interpolated on the rotation group, edited by undoable
commands, sampled at any frame rate. A plain evented Python document (no Qt)."""

from .commands import (Command, DeleteKeys, InsertKeys, MoveKeys, ReplaceKey, ReplaceKeys, ReplacePose, ScaleRange,
                       SetInterpolation, UndoStack)
from .document import MAX_SAMPLES, TIME_EPS_S, KeyEdit, Samples, Timeline, TimelineChange
from .keyframe import (INTERPOLATIONS, MAX_HINGE_RAD, MAX_TIME_S, R_WORLD_FROM_CAMERA_DEFAULT, Keyframe,
                       keyframe_from_pose, keyframe_from_solve, root_placement_from_view)

__all__ = [
    "Command", "DeleteKeys", "InsertKeys", "MoveKeys", "ReplaceKey", "ReplaceKeys", "ReplacePose", "ScaleRange",
    "SetInterpolation", "UndoStack", "MAX_SAMPLES", "TIME_EPS_S", "KeyEdit", "Samples", "Timeline", "TimelineChange", "INTERPOLATIONS",
    "MAX_HINGE_RAD", "MAX_TIME_S", "R_WORLD_FROM_CAMERA_DEFAULT", "Keyframe", "keyframe_from_pose",
    "keyframe_from_solve", "root_placement_from_view",
]
