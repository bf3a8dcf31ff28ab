"""The measuring wizard's slow work off the GUI thread: the puppet's bundle adjustment, and solving keys again.

:class:`EstimateThread` owns a :class:`puppetcam.selfcal.PuppetCalibrator` while it runs: it adds the frame-sets
taken since the last estimate, re-estimates warm from it and hands the calibrator back (the dialog touches it
only between runs, so no lock is needed). :class:`JobThread` runs any ``fn(progress)`` (the keys re-solved with
the measurement). Both report ``progress(stage, done, total)`` and end with ``succeeded(value)`` or
``failed(message)``; an unexpected exception is reported as a failure, never a crash.
"""

from __future__ import annotations

import logging

from PyQt6.QtCore import QThread, pyqtSignal

from puppetcam.selfcal import SelfcalError, fit_progress

log = logging.getLogger(__name__)


class JobThread(QThread):
    """Runs ``fn(progress)``; ``progress(stage, done, total)`` may be called from it."""

    progress = pyqtSignal(str, int, int)
    succeeded = pyqtSignal(object)
    failed = pyqtSignal(str)

    def __init__(self, fn, parent=None):
        super().__init__(parent)
        self.fn = fn

    def _report(self, stage, done, total):
        self.progress.emit(str(stage), int(done), int(total))

    def run(self):
        try:
            value = self.fn(self._report)
        except (SelfcalError, ValueError) as exc:  # too few poses, a pose repeated, a bad key: said plainly
            self.failed.emit(str(exc))
        except Exception as exc:  # numerical trouble and the like: reported, never a crash
            log.exception("measuring job failed")
            self.failed.emit(f"{type(exc).__name__}: {exc}")
        else:
            self.succeeded.emit(value)


class EstimateThread(JobThread):
    """Adds ``new_points`` (frame-sets as (points, coverage) pairs: points (S, C, M, 2) or (C, M, 2), coverage
    the detections' rim coverage or None) to ``calibrator`` and estimates;
    ``succeeded(SelfcalResult)``. The frame-sets stay added even when the estimate fails (too few poses yet)."""

    def __init__(self, calibrator, new_points, parent=None):
        self.calibrator = calibrator
        self.new_points = list(new_points)
        super().__init__(self._estimate, parent)

    def _estimate(self, progress):
        cal = self.calibrator
        for k, (pts, cov) in enumerate(self.new_points):
            cal.add(pts, cov)
            progress("solving", k + 1, len(self.new_points))
        return cal.estimate(progress=fit_progress(progress))
