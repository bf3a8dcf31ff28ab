"""Shared fixtures: the bundled puppet, seeded random generators, stand-in live cameras (``fake_cameras``)."""

import numpy as np
import pytest

from fake_camera import fake_cameras  # noqa: F401  (a fixture for every test)
from puppetcam.model import default_puppet


@pytest.fixture(scope="session")
def puppet():
    return default_puppet()


@pytest.fixture
def rng(request):
    # one seed per test, stable across runs and independent of test order
    seed = sum(map(ord, request.node.nodeid)) % (2**32)
    return np.random.default_rng(seed)
