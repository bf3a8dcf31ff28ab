"""The measuring wizard's Qt-free parts: the guided poses on a template, when a held pose is taken, and the
measurement's files written all or none."""

import numpy as np
import pytest

from app.measure_files import files_beside, write_measurement
from app.measure_poses import GUIDE, HoldTaker, guide_pose
from puppetcam.model import default_intrinsics, default_puppet, load_puppet
from puppetcam.model.kinematics import angles_from_pose, joint_positions
from puppetcam.selfcal import calibrate_puppet
from puppetcam.synth.selfcal import selfcal_session


def test_every_guided_pose_is_within_the_limits_and_each_is_its_own(puppet):
    positions = []
    for g in GUIDE:
        pose = guide_pose(puppet, g)
        angles = angles_from_pose(puppet, pose)
        k = 0
        for j in puppet.joints:
            if j.n_dof:
                a = angles[k:k + j.n_dof]
                assert np.all(a >= j.limits[:, 0] - 1e-9) and np.all(a <= j.limits[:, 1] + 1e-9), (g.name, j.name)
            k += j.n_dof
        positions.append(joint_positions(puppet, pose))
    for a in range(len(GUIDE)):
        for b in range(a):
            if GUIDE[a].yaw_deg == GUIDE[b].yaw_deg:
                assert np.abs(positions[a] - positions[b]).max() > 0.02 * puppet.height_m, (GUIDE[a].name,
                                                                                           GUIDE[b].name)


def test_a_pose_of_a_joint_the_puppet_lacks_is_skipped(puppet):
    from app.measure_poses import GuidePose
    pose = guide_pose(puppet, GuidePose("tail", "wag it", {"tail": {"Z": 30}, "l_elbow": 400}))
    assert np.isclose(pose.hinge_angle[puppet.index("l_elbow")], puppet.joints[puppet.index("l_elbow")].limits[0, 1])


def _frames(rng, base, n, noise=0.3):
    return [base + rng.normal(0, noise, base.shape) for _ in range(n)]


def test_a_hold_is_taken_once_as_its_mean_and_again_only_after_a_move():
    rng = np.random.default_rng(1)
    base = rng.uniform(100, 400, (2, 15, 2))
    taker = HoldTaker(min_hold_s=0.5)
    taken = []
    t = 0.0
    for pts in _frames(rng, base, 30) + _frames(rng, base + 40, 30):
        out = taker.feed(pts, t)
        if out is not None:
            taken.append((t, out))
        t += 1 / 30
    assert len(taken) == 2
    assert 0.5 <= taken[0][0] < 0.6 and 1.5 <= taken[1][0] < 1.6
    assert np.abs(taken[0][1] - base).max() < 0.4  # the mean of 16 noisy frames
    assert np.abs(taken[1][1] - (base + 40)).max() < 0.4


def test_a_hold_keeps_the_mean_rim_coverage_of_its_detections():
    rng = np.random.default_rng(3)
    base = rng.uniform(100, 400, (2, 15, 2))
    base[1, 4] = np.nan  # unseen by the second camera throughout
    taker = HoldTaker(min_hold_s=0.3)
    out, t = None, 0.0
    while out is None:
        cov = np.where(np.isfinite(base[..., 0]), 0.5 + 0.1 * rng.standard_normal((2, 15)), np.nan)
        cov[0, 2] = 0.9
        out = taker.feed(base + rng.normal(0, 0.2, base.shape), t, cov)
        t += 1 / 30
    assert abs(taker.coverage[0, 2] - 0.9) < 1e-12 and np.isnan(taker.coverage[1, 4])
    others = np.delete(taker.coverage.ravel(), [2, 15 + 4])
    assert np.abs(others - 0.5).max() < 0.1  # the mean of about ten frames
    # fed without coverage, it is not known
    taker = HoldTaker(min_hold_s=0.1)
    out, t = None, 0.0
    while out is None:
        out = taker.feed(base, t)
        t += 1 / 30
    assert np.isnan(taker.coverage).all()


def test_no_hold_while_moving_or_while_a_camera_loses_the_figure():
    rng = np.random.default_rng(2)
    base = rng.uniform(100, 400, (2, 15, 2))
    taker = HoldTaker(min_hold_s=0.3)
    t = 0.0
    for k in range(60):  # drifting 1 px a frame: never still for long
        assert taker.feed(base + k * 1.0, t) is None
        t += 1 / 30
    lost = base.copy()
    lost[1, :12] = np.nan  # camera 1 sees 3 markers
    for _ in range(30):
        assert taker.feed(lost, t) is None
        t += 1 / 30
    # a marker missing all along is fine: it stays NaN in the frame-set taken
    some = base.copy()
    some[0, 3] = np.nan
    outs = [taker.feed(some, t + k / 30) for k in range(20)]
    got = [o for o in outs if o is not None]
    assert len(got) == 1 and np.isnan(got[0][0, 3]).all() and np.isfinite(got[0][1]).all()


@pytest.fixture(scope="module")
def measured():
    rng = np.random.default_rng(8)
    s = selfcal_session(default_puppet(), rng, frame_sets=6, cameras=2)
    return calibrate_puppet(default_puppet(), [p[0] for p in s.points],
                            [default_intrinsics(c.width, c.height) for c in s.cameras])


def test_the_files_are_written_together_and_read_back(tmp_path, measured):
    files = write_measurement(measured, ("cam0", "cam1"), files_beside(tmp_path / "m", ("cam0", "cam1")))
    assert [p.name for p in files.all] == ["m.toml", "m.cam0.calib.yaml", "m.cam1.calib.yaml", "m.rig.json"]
    back = load_puppet(files.puppet)
    assert np.array_equal(back.marker_offsets_m, measured.puppet.marker_offsets_m)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in files.all)


def test_a_failed_write_leaves_every_previous_file(tmp_path, measured, monkeypatch):
    files = files_beside(tmp_path / "m.toml", ("cam0", "cam1"))
    for p in files.all:
        p.write_text(f"old {p.name}\n")
    import app.measure_files as mf
    real = mf.os.replace
    calls = []

    def flaky(src, dst):  # the third move fails: the two before it are undone
        calls.append(dst)
        if len(calls) == 7:
            raise OSError("disk full")
        return real(src, dst)
    monkeypatch.setattr(mf.os, "replace", flaky)
    with pytest.raises(OSError, match="disk full"):
        write_measurement(measured, ("cam0", "cam1"), files)
    for p in files.all:
        assert p.read_text() == f"old {p.name}\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in files.all)
