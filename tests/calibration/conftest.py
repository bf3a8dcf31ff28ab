"""Fixtures of the calibration tests (the scene itself is in calib_scene.py, importable by the tests)."""

import pytest

from calib_scene import CHARUCO, views


@pytest.fixture
def charuco_views():
    return [image for image, _, _ in views(CHARUCO, 25, 1)]
