"""Pose solving: Lowe's stabilised Levenberg-Marquardt fit of the puppet to marker points from many views."""

from .lm import LMSettings
from .result import Rig, SolveResult, SolverOptions, View
from .rig import rig_from_solves
from .solver import build_problem, limit_violation_deg, points_from_mapping, skeleton, solve

__all__ = ["LMSettings", "Rig", "SolveResult", "SolverOptions", "View", "build_problem", "rig_from_solves", "limit_violation_deg",
           "points_from_mapping", "skeleton", "solve"]
