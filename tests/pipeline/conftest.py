import numpy as np
import pytest

from puppetcam.model import default_puppet
from puppetcam.synth.motion import keyframe_motion
from puppetcam.synth.session import ring_of_cameras, write_synth_session

from pipeline_helpers import FPS, HOLD_S, KEYS, MOVE_S


@pytest.fixture(scope="session")
def held_session(tmp_path_factory):
    """A short two-camera synthetic session: three held poses with moves between them, and its truth."""
    puppet = default_puppet()
    rng = np.random.default_rng(77)
    motion = keyframe_motion(puppet, rng, keys=KEYS, hold_s=HOLD_S, move_s=MOVE_S, fps=FPS)
    folder = tmp_path_factory.mktemp("sessions") / "held"
    return write_synth_session(folder, puppet, motion, ring_of_cameras(2, spread_deg=70.0), rng)
