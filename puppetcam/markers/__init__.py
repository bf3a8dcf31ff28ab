"""Coloured-marker detection: colour profiles, the one-pass detector and shared-colour assignment."""

from .adapt import HueAdapter
from .assign import Assignment, assign_by_prediction
from .detector import Blobs, Detection, MarkerDetector
from .image import check_image
from .profile import (ColourProfile, MarkerColour, default_profile, learn_profile, load_positions, load_profile,
                      profile_from_colours, save_profile)

__all__ = [
    "HueAdapter", "Assignment", "assign_by_prediction",
    "Blobs", "Detection", "MarkerDetector", "check_image",
    "ColourProfile", "MarkerColour", "default_profile", "learn_profile", "load_positions", "load_profile",
    "profile_from_colours", "save_profile",
]
