"""App tests run on Qt's offscreen platform (no display needed)."""

import os

import pytest

os.environ["QT_QPA_PLATFORM"] = "offscreen"  # before any Qt import


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels():
    """Compile (or load from cache) the solver's and detector's kernels before any window waits for a fit:
    on a fresh checkout the first compilation takes longer than the tests' waits for a frame."""
    import cv2

    from puppetcam.data import sample_session
    from puppetcam.markers import MarkerDetector, default_profile
    from puppetcam.model import default_puppet
    from puppetcam.pipeline import Tracker, open_sources

    puppet = default_puppet()
    _, cams, _ = open_sources([sample_session("keyframes")])
    tracker = Tracker(puppet, cams, MarkerDetector(default_profile(puppet), puppet.marker_names), lock_rig_after=1)
    caps = [cv2.VideoCapture(str(sample_session("keyframes") / f"cam{c}.avi")) for c in range(2)]
    for _ in range(3):  # cold, warm, and locked-rig solves
        tracker.step([cap.read()[1] for cap in caps])
