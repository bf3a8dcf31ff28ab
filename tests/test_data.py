"""puppetcam.data: the bundled sample sessions by name."""

import pytest

from puppetcam import data
from puppetcam.capture import load_session
from puppetcam.shots.folder import load_shot_folder
from puppetcam.synth.samples import SAMPLES


def test_every_named_sample_is_a_session_the_renderer_makes():
    assert set(data.sample_sessions()) == set(SAMPLES)  # the renderer's names and seeds are the same samples
    assert data.sample_sessions("recording") == data.VIDEO_SESSIONS and data.sample_sessions("shots") == ("shots",)
    for name in data.sample_sessions("recording"):
        session = load_session(data.sample_session(name))
        assert len(session.cameras) == 2 and (data.sample_session(name) / "truth.json").is_file()


def test_the_shots_sample_is_a_shot_folder_with_truth_per_pose():
    folder = load_shot_folder(data.sample_session("shots"))
    assert folder.layout == "manifest" and folder.camera_ids == ("cam0",)
    assert [len(p.shots) for p in folder.poses] == [3, 2, 3]
    for pose in folder.poses:
        assert all(folder.path_of(s).is_file() for s in pose.shots)
        assert (folder.folder / pose.name / "truth.json").is_file()
    size = sum(p.stat().st_size for p in folder.folder.rglob("*") if p.is_file())
    assert size < 400_000  # small enough to ship in the checkout


def test_an_unknown_name_is_refused_naming_the_known_ones():
    with pytest.raises(ValueError, match=r"'dance'.*keyframes, shots, walk"):
        data.sample_session("dance")


def test_missing_samples_say_where_they_were_looked_for(monkeypatch, tmp_path):
    monkeypatch.setattr(data, "SAMPLES_DIR", tmp_path)
    with pytest.raises(FileNotFoundError, match="bundled sample is not there"):
        data.sample_session("walk")
    with pytest.raises(FileNotFoundError, match="bundled sample is not there"):
        data.sample_session("shots")
