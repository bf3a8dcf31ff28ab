"""Damaged videos cannot hang a replay: overwritten bytes, truncations, a zeroed header, frames of another size.

Every read loop must end, deliver no more frames than the container holds, never deliver a frame index twice
for a camera, and show every set a camera fell out of in ``FrameSet.missing``.
"""

import shutil

import numpy as np
import pytest

from puppetcam.capture import (CaptureError, ImageSequenceSource, MemorySource, MultiCapture, SessionWriter,
                               VideoFileSource, load_session, open_session, record, source_from_spec)
from video_helpers import damaged_variants, frame_number, numbered_image, write_images, write_video

N = 90  # frames of the undamaged video
CAP = 4 * N  # a loop that got this far has lost its way: fail instead of hanging the test run


def read_all(multi):
    sets = []
    with multi:
        for frameset in multi:
            sets.append(frameset)
            assert len(sets) <= CAP, "the replay does not end"
        status = {s.camera_id: s for s in multi.status()}
    return sets, status


def check(sets, status, damaged):
    """The invariants of a replay in which camera ``damaged`` reads a damaged file and the others are whole.
    A damaged header can give the file another rate (a raw MJPEG stream is 25 fps to FFmpeg): its frames then
    spread over more sets, within twice the video's length."""
    assert len(sets) <= 2 * N
    ids = sets[0].camera_ids if sets else ()
    for cid in ids:
        frames = [fs[cid] for fs in sets if fs[cid] is not None]
        indices = [f.index for f in frames]
        assert len(set(indices)) <= N
        assert all(b >= a for a, b in zip(indices, indices[1:]))  # repeats only when a camera's rate is lower
        stamps = [f.timestamp_s for f in frames]
        assert all(b >= a for a, b in zip(stamps, stamps[1:]))
        assert all(f.image.shape == (120, 160, 3) for f in frames)
        fell_out = [fs.index for fs in sets if cid in fs.fell_out]
        assert len(fell_out) == status[cid].missing
        if cid != damaged:
            assert not fell_out and [frame_number(f.image) for f in frames] == list(range(N))
        else:  # within the file's length, a set without this camera's frame is a set it fell out of
            assert all((fs[cid] is None) == (cid in fs.fell_out) for fs in sets if fs.index < N)
            assert status[cid].damaged <= status[cid].missing


@pytest.fixture(scope="module")
def videos(tmp_path_factory):
    """The whole video, a session recorded from the same frames, and the damaged copies of the video."""
    root = tmp_path_factory.mktemp("damaged")
    good = write_video(root / "good.avi", N)
    cams = [MemorySource(render=numbered_image, n_frames=N, camera_id=f"cam{i}") for i in range(2)]
    with MultiCapture(cams) as multi, SessionWriter(root / "session", multi.properties(), fps=30.0) as writer:
        record(multi, writer)
    variants = damaged_variants(good.read_bytes(), np.random.default_rng(11))
    paths = []
    for k, (label, data) in enumerate(variants):
        path = root / f"bad{k:02d}.avi"
        path.write_bytes(data)
        paths.append((label, path))
    return good, root / "session", paths


def _ids(n):
    return [f"v{k:02d}" for k in range(n)]


VARIANTS = range(32)


@pytest.mark.parametrize("k", VARIANTS, ids=_ids(len(VARIANTS)))
@pytest.mark.parametrize("threaded", [False, True], ids=["sync", "threaded"])
def test_lockstep_with_a_damaged_video_ends_and_flags_the_missing_frames(videos, k, threaded):
    good, _, bad = videos
    label, path = bad[k]
    multi = MultiCapture([VideoFileSource(good, camera_id="good"), source_from_spec(path, camera_id="bad")],
                         threaded=threaded, allow_missing=True)
    sets, status = read_all(multi)
    assert len(sets) >= N, label  # the whole camera goes on to its end
    check(sets, status, "bad")


@pytest.mark.parametrize("k", VARIANTS, ids=_ids(len(VARIANTS)))
def test_a_session_with_a_damaged_video_ends_and_flags_the_missing_frames(videos, tmp_path, k):
    _, session, bad = videos
    label, path = bad[k]
    folder = tmp_path / "session"
    shutil.copytree(session, folder)
    shutil.copyfile(path, folder / "cam1.avi")
    sets, status = read_all(open_session(folder))  # a video that cannot be opened is replayed without
    assert len(sets) == load_session(folder).sets == N, label
    check(sets, status, "cam1")
    got = [fs["cam1"] for fs in sets]
    assert all(f is None or f.timestamp_s == pytest.approx(fs.index / 30.0, abs=1e-5) for f, fs in zip(got, sets))


@pytest.mark.parametrize("k", VARIANTS, ids=_ids(len(VARIANTS)))
def test_a_damaged_video_alone_ends(videos, k):
    _, _, bad = videos
    label, path = bad[k]
    src = source_from_spec(path)
    try:
        src.open()
    except CaptureError as exc:
        assert str(path) in str(exc)
        return
    with src:
        frames = []
        for frame in src:
            frames.append(frame)
            assert len(frames) <= CAP
        count = src.properties.frame_count
    assert len(frames) <= (count if count is not None else N), label
    assert all(b.index > a.index and b.timestamp_s > a.timestamp_s for a, b in zip(frames, frames[1:]))


def test_a_session_none_of_whose_videos_opens_names_them(videos, tmp_path):
    _, session, _ = videos
    folder = tmp_path / "session"
    shutil.copytree(session, folder)
    for cid in ("cam0", "cam1"):
        (folder / f"{cid}.avi").write_bytes(b"not a video")
    with pytest.raises(CaptureError, match="no video of the session can be read") as err:
        open_session(folder).open()
    assert "cam0.avi" in str(err.value) and "cam1: not a video" in str(err.value)


def test_undecodable_last_frames_end_the_file_without_a_loop(videos):
    """The 'frame N forever' replay of issue 11 began with frames near the end that cannot be decoded."""
    good, _, _ = videos
    data = bytearray(good.read_bytes())
    chunks = [i for i in range(len(data) - 10) if data[i:i + 4] == b"00dc" and data[i + 8:i + 10] == b"\xff\xd8"]
    for i in chunks[-3:]:
        size = int.from_bytes(data[i + 4:i + 8], "little")
        data[i + 8:i + 8 + size] = bytes(size)  # the chunk is there, its JPEG is not
    path = good.parent / "tail.avi"
    path.write_bytes(bytes(data))
    for threaded in (False, True):
        sets, status = read_all(MultiCapture([VideoFileSource(path, camera_id="bad"),
                                              VideoFileSource(good, camera_id="good")], threaded=threaded))
        assert len(sets) == N
        shown = [frame_number(fs["bad"].image) for fs in sets if fs["bad"] is not None]
        assert shown == list(range(N - 3))
        assert [fs.index for fs in sets if fs.fell_out] == [N - 3, N - 2, N - 1]
        assert status["bad"].state == "ended" and "of 90" in status["bad"].reason


class ShortSeeking(MemorySource):
    """A file-like source whose seeks go back to the start and whose reads fail from frame ``bad`` on, until it is
    reopened: the pattern that made a reopened file deliver one early frame for ever."""

    def __init__(self, bad, **kw):
        super().__init__(**kw)
        self.bad = bad
        self.reads = 0

    def _seek(self, index):
        self._next = 0

    def _read(self):
        self.reads += 1
        if self._next >= self.bad:
            raise CaptureError(self.name, "frame cannot be decoded")
        return super()._read()


@pytest.mark.parametrize("threaded", [False, True], ids=["sync", "threaded"])
def test_a_reopened_file_never_goes_back_and_is_given_up(threaded):
    flaky = ShortSeeking(87, render=numbered_image, n_frames=N, camera_id="bad")
    good = MemorySource(render=numbered_image, n_frames=N, camera_id="good")
    sets, status = read_all(MultiCapture([flaky, good], threaded=threaded))
    assert len(sets) == N
    shown = [(fs.index, frame_number(fs["bad"].image)) for fs in sets if fs["bad"] is not None]
    assert shown == [(i, i) for i in range(87)]  # never an earlier frame after the reopens
    assert [fs.index for fs in sets if fs.fell_out] == [87, 88, 89]
    assert flaky.reads < 87 + 4 * 64 + 10  # each reopen gets a bounded number of reads to catch up


def test_a_fault_that_keeps_coming_back_is_given_up_after_max_reconnects():
    from puppetcam.capture import FaultySource

    src = FaultySource(MemorySource(render=numbered_image, n_frames=400, camera_id="bad"), "fail", after=2, times=None)
    sets, status = read_all(MultiCapture([src], max_reconnects=5))
    assert status["bad"].state == "lost" and status["bad"].reconnects == 5
    assert "after 5 reconnects" in status["bad"].reason and len(sets) < 30


def test_frames_of_another_size_spliced_into_an_image_sequence(tmp_path):
    write_images(tmp_path / "seq", 30)
    for k in (0, 7, 8, 20):
        write_images(tmp_path / "seq", 1, first=k, size=(320, 240))
    src = ImageSequenceSource(tmp_path / "seq")
    with src:  # frame 0 is spliced: the sequence's size comes from the first image, the rest do not fit it
        assert src.properties.size == (320, 240)
    write_images(tmp_path / "seq", 1, first=0)
    multi = MultiCapture([MemorySource(render=numbered_image, n_frames=30, camera_id="good"),
                          ImageSequenceSource(tmp_path / "seq", camera_id="bad")])
    sets, status = read_all(multi)
    assert len(sets) == 30
    assert [fs.index for fs in sets if fs.fell_out] == [7, 8, 20]
    assert status["bad"].missing == status["bad"].damaged == 3 and status["bad"].state == "ended"
    assert all(frame_number(fs["bad"].image) == fs.index for fs in sets if fs["bad"] is not None)


def test_a_lost_camera_falls_out_only_while_its_file_lasts(tmp_path):
    from puppetcam.capture import FaultySource

    short = write_video(tmp_path / "short.avi", 30)
    dead = FaultySource(VideoFileSource(short, camera_id="short"), "fail", after=10, reopen_failures=1000)
    sets, status = read_all(MultiCapture([MemorySource(render=numbered_image, n_frames=N, camera_id="good"), dead]))
    assert len(sets) == N and status["short"].state == "lost"
    assert [fs.index for fs in sets if fs.fell_out] == list(range(10, 30))  # not the sets past its 30 frames
    assert status["short"].missing == 20
