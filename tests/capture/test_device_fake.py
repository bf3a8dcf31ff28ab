"""DeviceSource against a stand-in for cv2.VideoCapture (no camera on this machine): the requested mode is set
in the right order, refusals are reported, and driver failures become CaptureErrors that MultiCapture survives."""

import logging

import cv2
import numpy as np
import pytest

from puppetcam.capture import CaptureError, DeviceSource, MultiCapture
from puppetcam.capture import device as device_module
from video_helpers import frame_number, numbered_image


class FakeCapture:
    """Behaves like an opened V4L2 camera; class attributes script its faults."""

    instances = []
    fail_grab_after = None  # grabs that succeed before the cable is pulled (per instance)
    empty_after = None
    opens_ok = True
    refuse = set()  # property ids the driver refuses
    mode = (320, 240)  # what the camera really gives

    def __init__(self, device, backend):
        self.device, self.backend = device, backend
        self.calls = []
        self.grabs = 0
        self.released = False
        FakeCapture.instances.append(self)

    def isOpened(self):
        return FakeCapture.opens_ok

    def set(self, prop, value):
        self.calls.append((prop, value))
        return prop not in FakeCapture.refuse

    def get(self, prop):
        return {cv2.CAP_PROP_FPS: 30.0, cv2.CAP_PROP_FOURCC: cv2.VideoWriter_fourcc(*"MJPG")}.get(prop, 0.0)

    def grab(self):
        if FakeCapture.fail_grab_after is not None and self.grabs >= FakeCapture.fail_grab_after:
            return False
        self.grabs += 1
        return True

    def retrieve(self):
        if FakeCapture.empty_after is not None and self.grabs > FakeCapture.empty_after:
            return True, np.zeros((0, 0, 3), np.uint8)
        return True, numbered_image(self.grabs - 1, FakeCapture.mode)

    def release(self):
        self.released = True


@pytest.fixture
def fake(monkeypatch):
    monkeypatch.setattr(device_module.cv2, "VideoCapture", FakeCapture)
    monkeypatch.setattr(DeviceSource, "_check_node", lambda self: None)
    monkeypatch.setattr(FakeCapture, "instances", [])
    return FakeCapture


def test_mode_is_requested_pixel_format_first_and_refusals_are_reported(fake, monkeypatch, caplog):
    monkeypatch.setattr(fake, "refuse", {cv2.CAP_PROP_WB_TEMPERATURE})
    src = DeviceSource(2, camera_id="cam1", width=640, height=480, fps=30, exposure=120, white_balance_k=4500)
    with caplog.at_level(logging.WARNING), src:
        props = src.properties
        frames = [src.read() for _ in range(3)]
    cap = fake.instances[0]
    assert cap.backend == cv2.CAP_V4L2 and cap.device == 2
    props_set = [p for p, _ in cap.calls]
    assert props_set[0] == cv2.CAP_PROP_FOURCC
    assert props_set.index(cv2.CAP_PROP_FRAME_WIDTH) < props_set.index(cv2.CAP_PROP_FPS)
    assert (cv2.CAP_PROP_AUTO_EXPOSURE, device_module.V4L2_EXPOSURE_MANUAL) in cap.calls
    assert (cv2.CAP_PROP_EXPOSURE, 120) in cap.calls and (cv2.CAP_PROP_BUFFERSIZE, 1) in cap.calls
    assert src.refused == ("white balance",)
    # the camera gave 320x240, not the 640x480 asked for: properties tell the truth, a warning says so
    assert (props.width, props.height, props.kind, props.fourcc) == (320, 240, "device", "MJPG")
    assert "requested width 640, the camera gives 320" in caplog.text
    assert "refused white balance" in caplog.text
    assert [f.index for f in frames] == [0, 1, 2] and [frame_number(f.image) for f in frames] == [0, 1, 2]
    assert frames[0].timestamp_s <= frames[1].timestamp_s <= frames[2].timestamp_s
    assert cap.released


def test_driver_failures_become_capture_errors(fake, monkeypatch):
    monkeypatch.setattr(fake, "opens_ok", False)
    with pytest.raises(CaptureError, match="cannot be opened as a camera"):
        DeviceSource(0).open()
    monkeypatch.setattr(fake, "opens_ok", True)
    monkeypatch.setattr(fake, "fail_grab_after", 0)
    with pytest.raises(CaptureError, match="opened but delivers no frames"):
        DeviceSource(0).open()
    monkeypatch.setattr(fake, "fail_grab_after", 3)
    with DeviceSource(0) as src, pytest.raises(CaptureError, match="/dev/video0: stopped delivering frames"):
        for _ in range(5):
            src.read()
    monkeypatch.setattr(fake, "fail_grab_after", None)
    monkeypatch.setattr(fake, "empty_after", 2)
    with DeviceSource(0) as src, pytest.raises(CaptureError, match="delivered an empty frame"):
        for _ in range(5):
            src.read()


def test_an_unplugged_camera_is_reopened_by_multicapture(fake, monkeypatch):
    monkeypatch.setattr(fake, "fail_grab_after", 4)  # every opened capture dies after 4 frames
    cams = [DeviceSource(0, camera_id="cam0"), DeviceSource(1, camera_id="cam1")]
    with MultiCapture(cams, timeout_s=0.5, retry_interval_s=0.0) as multi:
        assert multi.threaded  # devices get a capture thread each
        sets = [multi.read() for _ in range(11)]
    states = [s.status[0].state for s in sets]
    # 4 frames, unplugged, reopened at the next set: 4 more frames, unplugged again, reopened again
    assert states == ["ok"] * 4 + ["disconnected"] + ["ok"] * 4 + ["disconnected", "ok"]
    assert [s.present for s in sets] == [2] * 4 + [0] + [2] * 4 + [0, 2]
    assert sets[-1].status[0].reconnects == 2
    assert len(fake.instances) == 6 and all(c.released for c in fake.instances)
