"""Shots: several frames of one held pose (one webcam moved between them, or a turntable), solved together.

``ShotSet`` holds the shots (values only), ``solve_shots`` fits them with one free view per shot and checks that
the pose was held (``HeldPoseCheck``, ``PoseMoved``). docs/shots.md describes the method and its figures.
"""

from .held import HeldPoseCheck, HeldPoseOptions, PoseMoved, check_held_pose
from .shotset import MAX_IMAGE_BYTES, MAX_SHOTS, FrameSource, Shot, ShotSet
from .solve import ShotsResult, solve_shots

__all__ = ["HeldPoseCheck", "HeldPoseOptions", "PoseMoved", "check_held_pose", "MAX_IMAGE_BYTES", "MAX_SHOTS",
           "FrameSource", "Shot", "ShotSet", "ShotsResult", "solve_shots"]
