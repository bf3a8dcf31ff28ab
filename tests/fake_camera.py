"""A stand-in for cv2.VideoCapture on a V4L2 camera, for tests that open live cameras (none exist on the
build machines): it takes the mode it is asked for and delivers black frames of that size."""

import cv2
import numpy as np
import pytest

from puppetcam.capture import DeviceSource
from puppetcam.capture import device as device_module


class FakeCamera:
    """cv2.VideoCapture for a V4L2 camera that takes the mode it is asked for; ``broken`` devices do not open."""

    instances = []
    broken = set()

    def __init__(self, device, backend):
        self.device, self.props = device, {}
        FakeCamera.instances.append(self)

    def isOpened(self):
        return self.device not in FakeCamera.broken

    def set(self, prop, value):
        self.props[prop] = value
        return True

    def get(self, prop):
        return self.props.get(prop, 0.0)

    def grab(self):
        return True

    def retrieve(self):
        w, h = int(self.props.get(cv2.CAP_PROP_FRAME_WIDTH, 64)), int(self.props.get(cv2.CAP_PROP_FRAME_HEIGHT, 48))
        return True, np.zeros((h, w, 3), np.uint8)

    def release(self):
        pass


@pytest.fixture
def fake_cameras(monkeypatch):
    monkeypatch.setattr(device_module.cv2, "VideoCapture", FakeCamera)
    monkeypatch.setattr(DeviceSource, "_check_node", lambda self: None)
    monkeypatch.setattr(FakeCamera, "instances", [])
    monkeypatch.setattr(FakeCamera, "broken", set())
    return FakeCamera
