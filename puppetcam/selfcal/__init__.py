"""Measuring a puppet and its cameras from the puppet itself (docs/selfcal.md): bone lengths (optionally
left/right symmetric), marker offsets, each camera's focal length (principal point and k1 optional) and the rig,
by bundle adjustment over frame-sets of varied held poses.

``calibrate_puppet`` runs it in one call; ``PuppetCalibrator`` adds frame-sets one at a time and re-estimates.
No Qt here: the app's wizard drives the calibrator.
"""

from .calibrate import (MIN_POSE_SETS, STAGES, PuppetCalibrator, SelfcalResult, calibrate_puppet, fit_progress,
                        measured_puppet)
from .options import SelfcalError, SelfcalOptions
from .report import Estimate

__all__ = ["Estimate", "MIN_POSE_SETS", "PuppetCalibrator", "STAGES", "SelfcalError", "SelfcalOptions",
           "SelfcalResult", "calibrate_puppet", "fit_progress", "measured_puppet"]
