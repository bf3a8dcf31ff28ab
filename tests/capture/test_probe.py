"""Listing cameras (V4L2 nodes from a stand-in /dev and /sys, OpenCV indices from a stand-in VideoCapture) and
the DeviceMode a camera is asked for, down to the properties DeviceSource sets on the driver."""

import time

import cv2
import pytest

from puppetcam.capture import CameraInfo, DeviceMode, DeviceSource, list_cameras, parse_size



def _fake_v4l2(tmp_path, nodes):
    """nodes : {"video0": ("HD Webcam", "0") or None (no sysfs entry)}; plus entries that are not video nodes."""
    dev, sysfs = tmp_path / "dev", tmp_path / "sys"
    dev.mkdir()
    sysfs.mkdir()
    for entry in ("vbi0", "videoX", "media0", "video"):
        (dev / entry).write_text("")
    for node, info in nodes.items():
        (dev / node).write_text("")
        if info is not None:
            (sysfs / node).mkdir()
            (sysfs / node / "name").write_text(info[0] + "\n")
            (sysfs / node / "index").write_text(info[1] + "\n")
    return dev, sysfs


def test_v4l2_nodes_are_listed_in_device_order_with_their_names(tmp_path):
    dev, sysfs = _fake_v4l2(tmp_path, {"video10": ("Cam B", "0"), "video2": ("Cam A", "0"),
                                       "video3": ("Cam A", "1"), "video0": None})
    found = list_cameras(linux=True, dev_dir=dev, sysfs_dir=sysfs)
    assert [c.device for c in found] == [0, 2, 3, 10]
    assert [c.path for c in found] == ["/dev/video0", "/dev/video2", "/dev/video3", "/dev/video10"]
    assert [c.name for c in found] == ["", "Cam A", "Cam A", "Cam B"]
    assert [c.node_index for c in found] == [None, 0, 1, 0]
    assert found[1].label == "/dev/video2 (Cam A)" and "metadata" in found[2].label
    assert found[0].label == "/dev/video0"


def test_no_dev_folder_means_no_cameras(tmp_path):
    assert list_cameras(linux=True, dev_dir=tmp_path / "missing", sysfs_dir=tmp_path) == ()


class FakeIndexCapture:
    """cv2.VideoCapture(index) on a machine with ``present`` cameras."""

    present = 2
    tried = []

    def __init__(self, index):
        FakeIndexCapture.tried.append(index)
        self.index = index
        self.released = False

    def isOpened(self):
        return self.index < FakeIndexCapture.present

    def release(self):
        self.released = True


def test_elsewhere_indices_are_tried_up_to_the_first_that_fails(monkeypatch):
    monkeypatch.setattr(FakeIndexCapture, "tried", [])
    found = list_cameras(linux=False, open_capture=FakeIndexCapture, max_index=8)
    assert found == (CameraInfo(0, "camera 0"), CameraInfo(1, "camera 1"))
    assert FakeIndexCapture.tried == [0, 1, 2]
    assert list_cameras(linux=False, open_capture=FakeIndexCapture, max_index=1) == (CameraInfo(0, "camera 0"),)
    with pytest.raises(ValueError, match="max_index"):
        list_cameras(linux=False, open_capture=FakeIndexCapture, max_index=-1)


def test_probing_this_machine_is_quick_and_opens_nothing():
    t = time.monotonic()
    found = list_cameras()
    assert isinstance(found, tuple) and all(isinstance(c, CameraInfo) for c in found)
    assert time.monotonic() - t < 1.0


@pytest.mark.parametrize("text,size", [("1280x720", (1280, 720)), (" 640 X 480 ", (640, 480))])
def test_parse_size(text, size):
    assert parse_size(text) == size


@pytest.mark.parametrize("text", ["12x", "x480", "0x480", "1280*720", "", "1280x720x3", "-640x480"])
def test_parse_size_rejects_what_is_not_a_size(text):
    with pytest.raises(ValueError, match="WIDTHxHEIGHT"):
        parse_size(text)


@pytest.mark.parametrize("kwargs,match", [
    ({"width": 640.5, "height": 480}, "width"), ({"width": 0, "height": 480}, "width"),
    ({"width": True, "height": 480}, "width"), ({"width": 640}, "both width and height"),
    ({"fps": 0}, "fps"), ({"fps": "30"}, "fps"), ({"fourcc": "MJ"}, "fourcc"),
])
def test_device_mode_is_validated(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DeviceMode(**kwargs)


def test_device_mode_values():
    mode = DeviceMode(1280.0, 720, 15)
    assert (mode.width, mode.height, mode.fps, mode.fourcc) == (1280, 720, 15.0, "MJPG")
    assert isinstance(mode.width, int) and mode.size == (1280, 720)
    assert str(mode) == "1280x720 15 fps MJPG"
    assert DeviceMode().options() == {"width": None, "height": None, "fps": None, "fourcc": "MJPG"}
    assert str(DeviceMode(fourcc=None)) == "default size driver's format"


@pytest.mark.parametrize("fourcc", ["MJPG", None])
def test_a_device_mode_reaches_the_driver(fake_cameras, fourcc):
    with DeviceSource(0, **DeviceMode(1280, 720, 15, fourcc).options()) as src:
        props = src.properties
    cap = fake_cameras.instances[0].props
    assert cap[cv2.CAP_PROP_FRAME_WIDTH] == 1280 and cap[cv2.CAP_PROP_FRAME_HEIGHT] == 720
    assert cap[cv2.CAP_PROP_FPS] == 15.0
    assert (cv2.CAP_PROP_FOURCC in cap) == (fourcc is not None)
    assert (props.width, props.height, props.fps) == (1280, 720, 15.0)
