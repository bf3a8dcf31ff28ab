"""From frames to animation: the tracker (detect, solve, remember), key selection and offline replay.

Joins the stages in the order data flows: capture -> markers -> solve -> timeline.
"""

from .keys import MODES, EveryNth, HoldKeys, key_selector
from .replay import FrameRow, ReplayReport, open_sources, replay
from .tracker import FrameFit, Tracker, predict_px

__all__ = ["MODES", "EveryNth", "HoldKeys", "key_selector", "FrameRow", "ReplayReport", "open_sources", "replay",
           "FrameFit", "Tracker", "predict_px"]
