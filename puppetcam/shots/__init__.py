"""Shots: several frames of one held pose (one webcam moved between them, or a turntable), solved together.

``ShotSet`` holds the shots (values only), ``solve_shots`` fits them with one free view per shot (a locked
rig's shots of one moment sharing one, ``ShotRig``) and checks that the pose was held (``HeldPoseCheck``,
``PoseMoved``). docs/shots.md describes the method and its figures.

The values import nothing of the solver (the timeline's keys hold shot sets); the solving names are imported on
first use.
"""

from .._lazy import attach
from .shotset import MAX_IMAGE_BYTES, MAX_SHOTS, FrameSource, Shot, ShotSet

__getattr__, __dir__, _lazy = attach(__name__, names={
    ".held": ["HeldPoseCheck", "HeldPoseOptions", "PoseMoved", "check_held_pose"],
    ".solve": ["ShotsResult", "fit_shots", "solve_shots"],
    ".rig": ["ShotBlocks", "ShotRig", "shot_blocks"],
    ".advice": ["ShotAdvice", "shot_advice"],
    ".encode": ["encode_frame", "live_source"],
})
__all__ = sorted(_lazy + ["MAX_IMAGE_BYTES", "MAX_SHOTS", "FrameSource", "Shot", "ShotSet"])
