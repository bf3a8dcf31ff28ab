"""A locked rig among the shots' cameras: shots of one moment share one pose block, the others keep free views."""

import json

import numpy as np
import pytest

import puppetcam
from puppetcam.model.kinematics import Skeleton
from puppetcam.model.views import Rig
from puppetcam.project import CameraEntry, Project, load_project, save_project
from puppetcam.shots import Shot, ShotRig, ShotSet, shot_blocks, solve_shots
from puppetcam.synth.problems import pinhole
from puppetcam.synth.shots import rig_shots
from puppetcam.timeline import Timeline, keyframe_from_solve

PUPPET = puppetcam.default_puppet()
SKEL = Skeleton(PUPPET)
M = len(PUPPET.marker_names)


def _errors_pct(result, pose):
    P = SKEL.marker_positions(result.pose.R_local)
    return np.linalg.norm(P - SKEL.marker_positions(pose.R_local), axis=1) / PUPPET.height_m * 100.0


def _rig_relation_deg(result, a, b, rig):
    """How far shot b's view is from what the rig says given shot a's view: the rotations' Frobenius distance
    (about the angle in radians when small) and the translations' distance."""
    Va, Vb = result.views[a], result.views[b]
    R_rel, t_rel = rig.rig.R_cam_from_rig[1], rig.rig.t_cam_from_rig[1]
    R_pred = R_rel @ Va.R_cam_from_root
    t_pred = R_rel @ Va.t_cam_from_root + t_rel
    return np.linalg.norm(R_pred - Vb.R_cam_from_root), np.linalg.norm(t_pred - Vb.t_cam_from_root)


def _shot(camera_id, moment=None, points=None):
    pts = np.full((M, 2), 100.0) if points is None else points
    return Shot(pts, camera_id, pinhole(), None, moment)


def test_shots_of_one_moment_by_rig_cameras_share_a_block():
    rig = ShotRig(("a", "b"), Rig(np.stack([np.eye(3)] * 2), np.array([[0, 0, 0], [-0.3, 0, 0.0]])))
    shots = ShotSet((_shot("a", "1"), _shot("b", "1"), _shot("hand"), _shot("a", "2"), _shot("b", "2"),
                     _shot("a", "3"), _shot("hand", "3")))
    blocks = shot_blocks(shots, rig)
    # moments 1 and 2 locked; "a" alone in the rig at moment 3 and every other shot free
    assert blocks.units == ((0, 1), (2,), (3, 4), (5,), (6,))
    assert blocks.locked == (True, False, True, False, False)
    assert blocks.cam_block.tolist() == [0, 0, 1, 2, 2, 3, 4]
    np.testing.assert_allclose(blocks.t_cam_from_block[4], [-0.3, 0, 0])
    np.testing.assert_allclose(blocks.t_cam_from_block[5], 0.0)  # free: identity
    free = shot_blocks(shots)
    assert free.units == tuple((s,) for s in range(7)) and not free.any_locked


def test_bad_rigs_and_moments_are_named():
    with pytest.raises(ValueError, match="already took shot 1 at moment '1'"):
        ShotSet((_shot("a", "1"), _shot("a", "1")))
    with pytest.raises(ValueError, match="moment must be None or a non-empty string"):
        _shot("a", 3)
    with pytest.raises(ValueError, match="distinct"):
        ShotRig(("a", "a"), Rig(np.stack([np.eye(3)] * 2), np.zeros((2, 3))))
    with pytest.raises(ValueError, match="2 camera"):
        ShotRig(("a", "b", "c"), Rig(np.stack([np.eye(3)] * 2), np.zeros((2, 3))))
    with pytest.raises(ValueError, match="rig must be a ShotRig"):
        solve_shots(PUPPET, ShotSet((_shot("a"), _shot("b"))), rig="cam0")
    with pytest.raises(ValueError, match="at least two cameras"):
        ShotRig.from_cameras([CameraEntry("a", pinhole())])


@pytest.mark.parametrize("hand_shots", [0, 1])
def test_a_locked_rig_keeps_its_relative_pose_and_finds_the_truth(hand_shots):
    medians_rig, medians_free = [], []
    for seed in range(6):
        s = rig_shots(PUPPET, np.random.default_rng(seed), rig_deg=40.0, hand_shots=hand_shots)
        free = solve_shots(PUPPET, s.shot_set)
        out = solve_shots(PUPPET, s.shot_set, rig=s.rig)
        assert out and out.blocks.locked[0] and len(out.result.views) == 2 + hand_shots
        e = _errors_pct(out.result, s.pose)
        assert e.max() < 5.0, (seed, e.max())
        angle, dist = _rig_relation_deg(out.result, 0, 1, s.rig)
        assert angle < 1e-9 and dist < 1e-9  # the rig's views follow from one block exactly
        angle_free, _ = _rig_relation_deg(free.result, 0, 1, s.rig)
        assert angle_free > 1e-5  # free views only roughly keep it (noise)
        medians_rig.append(np.median(e))
        medians_free.append(np.median(_errors_pct(free.result, s.pose)))
        if hand_shots:
            assert "locked together" in out.message and out.held is not None and out.held.held, out.message
        else:
            assert out.held is None and "one moment" in out.message
    assert np.median(medians_rig) <= 0.4


def test_a_rig_shot_with_two_markers_is_placed_by_its_partner():
    s = rig_shots(PUPPET, np.random.default_rng(4), hand_shots=1)
    pts = s.shot_set[1].points_px.copy()
    keep = np.flatnonzero(np.isfinite(pts[:, 0]))[:2]
    few = np.full_like(pts, np.nan)
    few[keep] = pts[keep]
    shots = ShotSet((s.shot_set[0], s.shot_set[1].replace(points_px=few), s.shot_set[2]))
    assert not solve_shots(PUPPET, shots)  # free views: the shot cannot place itself
    out = solve_shots(PUPPET, shots, rig=s.rig)
    assert out, out.message
    assert np.max(_errors_pct(out.result, s.pose)) < 5.0


def test_a_move_between_moments_is_named_never_between_shots_of_one_moment():
    found = 0
    for seed in range(8):
        s = rig_shots(PUPPET, np.random.default_rng([seed, 1]), n_moments=2, hand_shots=1, move_fraction=0.12)
        out = solve_shots(PUPPET, s.shot_set, rig=s.rig)
        moments = s.shot_set.moments
        for mv in out.moved:
            a, b = mv.shots
            assert moments[a] is None or moments[a] != moments[b], (seed, out.message)
        found += bool({j for mv in out.moved for j in mv.joints} & set(s.moved_markers))
    assert found >= 6


def test_moments_survive_the_project_file_and_rig_from_project_cameras(tmp_path):
    s = rig_shots(PUPPET, np.random.default_rng(2), hand_shots=1)
    cams = [CameraEntry(cid, pinhole(), R, t) for cid, R, t in
            zip(s.rig.camera_ids, s.rig.rig.R_cam_from_rig, s.rig.rig.t_cam_from_rig)] + [CameraEntry("hand", pinhole())]
    rig = ShotRig.from_cameras(cams)
    assert rig.camera_ids == ("rig0", "rig1")
    out = solve_shots(PUPPET, s.shot_set, rig=rig)
    key = keyframe_from_solve(1.0, out.result).replace(shots=s.shot_set)
    project = Project.for_puppet(PUPPET, name="rig", timeline=Timeline(PUPPET, [key]))
    path = tmp_path / "p.puppetcam"
    save_project(path, project)
    doc = json.loads(path.read_text())
    assert [sh.get("moment") for sh in doc["timeline"]["keys"][0]["shots"]] == ["1", "1", None]
    again = load_project(path).timeline.keys[0].shots
    assert again == s.shot_set and again.moments == ("1", "1", None)
