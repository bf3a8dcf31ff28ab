"""From frames to animation: the tracker (detect, solve, remember), key selection and offline replay.

Joins the stages in the order data flows: capture -> markers -> solve -> timeline.
"""

from .keys import MODES, EveryNth, HoldKeys, key_selector
from .replay import FrameRow, ReplayReport, open_sources, replay
from .framefit import FrameFit, predict_px
from .tracker import Tracker

__all__ = ["MODES", "EveryNth", "HoldKeys", "key_selector", "FrameRow", "ReplayReport", "open_sources", "replay",
           "FrameFit", "Tracker", "predict_px"]
