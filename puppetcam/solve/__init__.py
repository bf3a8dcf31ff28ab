"""Pose solving: Lowe's stabilised Levenberg-Marquardt fit of the puppet to marker points from many views.

The package is callable: ``puppetcam.solve(puppet, points_px, cameras)`` is :func:`solve` (the top-level entry
point and this subpackage share the name ``puppetcam.solve``, and the import system sets a package's attribute
to its submodule, so the submodule answers the call).
"""

import inspect
import sys
import types

from .lm import LMSettings
from .result import Rig, SolveResult, SolverOptions, View
from .rig import rig_from_solves
from .solver import build_problem, limit_violation_deg, points_from_mapping, skeleton, solve

__all__ = ["LMSettings", "Rig", "SolveResult", "SolverOptions", "View", "build_problem", "rig_from_solves", "limit_violation_deg",
           "points_from_mapping", "skeleton", "solve"]


class _CallableModule(types.ModuleType):
    def __call__(self, *args, **kwargs):
        return solve(*args, **kwargs)


__signature__ = inspect.signature(solve)
sys.modules[__name__].__class__ = _CallableModule
