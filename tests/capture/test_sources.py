"""Single frame sources: video files, image sequences, devices (errors only: no camera here), memory."""

import os
import sys

import numpy as np
import pytest

from puppetcam.capture import (CaptureError, DeviceSource, Frame, ImageSequenceSource, MemorySource,
                               VideoFileSource, source_from_spec, source_kind)
from video_helpers import frame_number, numbered_image, write_images, write_video

CONTAINERS = [("MJPG", "avi"), ("FFV1", "avi"), ("mp4v", "mp4"), ("XVID", "avi"), ("MJPG", "mkv")]


def test_frame_is_a_checked_read_only_value():
    image = numbered_image(3)
    frame = Frame(image, 3, 0.1, "cam0")
    assert not frame.image.flags.writeable and image.flags.writeable
    assert (frame.width, frame.height) == (160, 120) and not frame.empty
    with pytest.raises(ValueError, match="uint8"):
        Frame(image.astype(float), 0, 0.0, "cam0")
    with pytest.raises(ValueError, match="camera_id"):
        Frame(image, 0, 0.0, "")
    with pytest.raises(ValueError, match="index"):
        Frame(image, -1, 0.0, "cam0")


@pytest.mark.parametrize("fourcc,ext", CONTAINERS)
def test_video_reads_every_frame_with_index_and_timestamp(tmp_path, fourcc, ext):
    path = write_video(tmp_path / f"v.{ext}", 25, fourcc=fourcc, fps=25.0)
    with VideoFileSource(path, camera_id="left") as src:
        props = src.properties
        assert (props.width, props.height, props.fps, props.kind) == (160, 120, 25.0, "video")
        assert props.seekable and not props.live
        frames = list(src)
    assert [f.index for f in frames] == list(range(25))
    assert [frame_number(f.image) for f in frames] == list(range(25))
    assert all(f.camera_id == "left" for f in frames)
    np.testing.assert_allclose([f.timestamp_s for f in frames], np.arange(25) / 25.0, atol=1.5e-3)


@pytest.mark.parametrize("fourcc,ext", CONTAINERS)
def test_video_seeks_exactly(tmp_path, fourcc, ext):
    path = write_video(tmp_path / f"v.{ext}", 90, fourcc=fourcc)
    rng = np.random.default_rng(7)
    targets = list(rng.integers(0, 90, size=12)) + [0, 89, 45, 46, 44, 10]
    with VideoFileSource(path) as src:
        for target in targets:
            src.seek(int(target))
            frame = src.read()
            assert frame.index == target
            assert frame_number(frame.image) == target, f"seek to {target} decoded {frame_number(frame.image)}"
            assert frame.timestamp_s == pytest.approx(target / 30.0, abs=1.5e-3)
        src.seek(89)
        src.read()
        assert src.read() is None  # end of the file


def test_video_seek_past_the_end_gives_end(tmp_path):
    with VideoFileSource(write_video(tmp_path / "v.avi", 10)) as src:
        src.seek(50)
        assert src.read() is None


def test_truncated_video_ends_where_it_is_cut_and_says_so(tmp_path, caplog):
    path = write_video(tmp_path / "cut.avi", 60)
    size = path.stat().st_size
    with open(path, "r+b") as fh:
        fh.truncate(int(size * 0.5))
    with VideoFileSource(path) as src:
        frames = list(src)
        assert src.properties.frame_count == 60  # the header's count: a reader can tell what is missing
        reason = src.end_reason
    assert 20 <= len(frames) < 35
    assert [frame_number(f.image) for f in frames] == [f.index for f in frames] == list(range(len(frames)))
    assert "truncated" in reason and f"of 60" in reason
    assert any(str(path) in r.getMessage() and "truncated" in r.getMessage() for r in caplog.records)


@pytest.mark.parametrize("make,reason", [
    (lambda p: p / "missing.avi", "no such file"),
    (lambda p: p, "is a folder"),
    (lambda p: (p / "notes.avi").write_text("not a video at all " * 20) and p / "notes.avi", "not a video"),
])
def test_video_open_errors_name_the_file(tmp_path, make, reason):
    path = make(tmp_path)
    with pytest.raises(CaptureError, match=reason) as err:
        VideoFileSource(path).open()
    assert str(path) in str(err.value)
    assert isinstance(err.value, OSError)  # the CLI prints OSError as one line


def test_reading_a_closed_source_is_an_error(tmp_path):
    src = VideoFileSource(write_video(tmp_path / "v.avi", 3))
    with pytest.raises(CaptureError, match="not open"):
        src.read()
    with pytest.raises(CaptureError, match="not open"):
        _ = src.properties


def test_image_folder_in_natural_order_and_seek(tmp_path):
    folder = tmp_path / "shots"
    write_images(folder, 12, pattern="img{}.png")  # img2 must come before img10
    (folder / "readme.txt").write_text("ignored")
    with ImageSequenceSource(folder, fps=10.0) as src:
        assert src.properties.frame_count == 12 and src.properties.kind == "images"
        frames = list(src)
        assert [frame_number(f.image) for f in frames] == list(range(12))
        assert frames[5].timestamp_s == pytest.approx(0.5)
        src.seek(7)
        assert frame_number(src.read().image) == 7


def test_image_pattern_with_gaps_and_start_number(tmp_path):
    write_images(tmp_path, 5, first=3)  # frame_0003 .. frame_0007
    (tmp_path / "frame_0005.png").unlink()
    (tmp_path / "frame_12.png").write_bytes(b"")  # does not match %04d
    src = ImageSequenceSource(str(tmp_path / "frame_%04d.png"))
    with src:
        numbers = [frame_number(f.image) for f in src]
    assert numbers == [3, 4, 6, 7]


def test_image_sequence_errors_name_the_file(tmp_path):
    with pytest.raises(CaptureError, match="contains no image files"):
        ImageSequenceSource(tmp_path).open()
    with pytest.raises(CaptureError, match="no file matches"):
        ImageSequenceSource(str(tmp_path / "frame_%04d.png")).open()
    (tmp_path / "frame_0000.png").write_bytes(b"garbage")
    with pytest.raises(CaptureError, match="none of its 1 files is an image"):
        ImageSequenceSource(tmp_path).open()
    with pytest.raises(ValueError, match="fps"):
        ImageSequenceSource(tmp_path, fps=0)


def test_damaged_images_are_skipped_and_leave_a_gap(tmp_path):
    write_images(tmp_path, 6)
    (tmp_path / "frame_0000.png").write_bytes(b"garbage")  # the size comes from the first readable image
    (tmp_path / "frame_0003.png").write_bytes(b"garbage")
    write_images(tmp_path, 1, first=4, size=(80, 60))  # frame 4 is spliced in at another size
    with ImageSequenceSource(tmp_path) as src:
        assert src.properties.size == (160, 120) and src.properties.frame_count == 6
        frames = list(src)
        skipped = src.skipped
    assert [f.index for f in frames] == [frame_number(f.image) for f in frames] == [1, 2, 5]
    assert [i for i, _ in skipped] == [0, 3, 4]
    assert "frame_0003.png is not an image" in skipped[1][1] and "frame_0004.png is 80x60" in skipped[2][1]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="device paths are Linux's /dev/videoN")
def test_device_errors_name_the_device(tmp_path):
    index = next(i for i in range(60, 200) if not os.path.exists(f"/dev/video{i}"))
    with pytest.raises(CaptureError, match=rf"/dev/video{index}: no such device.*v4l2-ctl --list-devices"):
        DeviceSource(index).open()
    fake = tmp_path / "video0"
    fake.write_text("")
    with pytest.raises(CaptureError, match="is not a device node"):
        DeviceSource(str(fake)).open()
    with pytest.raises(ValueError, match="fourcc"):
        DeviceSource(0, fourcc="MJPEG")
    with pytest.raises(ValueError, match="width"):
        DeviceSource(0, width=-640)


def test_source_spec(tmp_path):
    write_images(tmp_path / "seq", 2)
    assert source_kind(0) == source_kind("2") == source_kind("/dev/video3") == "device"
    assert source_kind(str(tmp_path / "seq")) == source_kind("x/frame_%04d.png") == "images"
    assert source_kind("take.mp4") == "video"
    assert isinstance(source_from_spec("1", width=320), DeviceSource)
    assert isinstance(source_from_spec(tmp_path / "seq"), ImageSequenceSource)
    assert isinstance(source_from_spec("take.avi", camera_id="cam3"), VideoFileSource)
    with pytest.raises(ValueError, match="source"):
        source_kind("")


def test_memory_source_live_pacing_drops_frames_it_was_not_read_in_time():
    import time

    src = MemorySource(render=lambda i: numbered_image(i), live=True, pace=True, fps=100.0)
    with src:
        first = src.read()
        time.sleep(0.055)
        later = src.read()
    assert later.index >= first.index + 5  # the camera went on while nobody read
    assert later.timestamp_s > first.timestamp_s


class _LyingCapture:
    """A cv2.VideoCapture whose header claims another frame size than its frames have."""

    def __init__(self, cap, size):
        self._cap, self._size = cap, size

    def get(self, prop):
        import cv2

        if prop == cv2.CAP_PROP_FRAME_WIDTH:
            return self._size[0]
        if prop == cv2.CAP_PROP_FRAME_HEIGHT:
            return self._size[1]
        return self._cap.get(prop)

    def __getattr__(self, name):
        return getattr(self._cap, name)


@pytest.mark.parametrize("claimed", [(320, 240), (0, 0)])
def test_a_header_that_lies_about_the_frame_size_gives_way_to_the_frames(tmp_path, monkeypatch, claimed):
    path = write_video(tmp_path / "v.avi", 20)
    real = VideoFileSource._capture
    monkeypatch.setattr(VideoFileSource, "_capture", lambda self: _LyingCapture(real(self), claimed))
    with VideoFileSource(path) as src:
        assert src.properties.size == (160, 120)
        frames = list(src)
    assert [frame_number(f.image) for f in frames] == list(range(20))
