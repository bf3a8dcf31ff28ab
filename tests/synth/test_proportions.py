"""Synthetic truth for measuring a puppet: random proportions, markers off-centre, cameras of unknown focal length."""

import math

import numpy as np
import pytest

from puppetcam.markers import MarkerDetector, default_profile
from puppetcam.model import Skeleton, load_puppet, same_puppet, save_puppet
from puppetcam.synth.disturb import Degradation, degrade
from puppetcam.synth.problems import look_at, random_pose
from puppetcam.synth.proportions import (limb_direction, mirror_pairs, random_puppet, unknown_focal_cameras,
                                         unknown_focal_intrinsics)
from puppetcam.synth.raster import Raster
from puppetcam.synth.render import render_figure

CLEAN = Degradation(gain=1.0, white_balance_rgb=(1.0, 1.0, 1.0), blur_sigma_px=0.5, noise_sigma=0.0,
                    jpeg_quality=None)


def _ratios(p, base):
    return np.linalg.norm(p.bone_offsets_m[1:], axis=1) / np.linalg.norm(base.bone_offsets_m[1:], axis=1)


@pytest.mark.parametrize("symmetric", [True, False])
def test_bones_scale_within_the_spread(puppet, rng, symmetric):
    p = random_puppet(puppet, rng, symmetric=symmetric)
    ratio = _ratios(p, puppet)
    assert np.all((ratio >= 0.8 - 1e-12) & (ratio <= 1.2 + 1e-12)) and ratio.std() > 0.05
    # every bone keeps its direction
    for a, b in zip(p.bone_offsets_m[1:], puppet.bone_offsets_m[1:]):
        assert np.allclose(np.cross(a, b), 0.0, atol=1e-15)
    pairs = [(i, k) for i, k in mirror_pairs(puppet).items() if i < k]
    assert len(pairs) == 6  # shoulders, elbows, wrists, hips, knees, ankles
    twins = [np.isclose(ratio[i - 1], ratio[k - 1], rtol=0, atol=1e-12) for i, k in pairs]
    assert all(twins) if symmetric else not any(twins)
    assert p.joint_names == puppet.joint_names and p.n_internal == puppet.n_internal
    assert 0.25 < p.height_m < 0.36 and p.height_m != puppet.height_m


def test_markers_sit_on_the_limb_surface(puppet, rng):
    p = random_puppet(puppet, rng)
    off = p.marker_offsets_m
    length = np.linalg.norm(off, axis=1)
    assert np.all((length >= 0.7 * 0.009 - 1e-12) & (length <= 1.3 * 0.009 + 1e-12))
    for m, i in enumerate(p.marker_joints):
        assert abs(np.dot(off[m], limb_direction(p, i))) < 1e-12  # perpendicular to the limb
    # random directions around the limbs: not all on one side
    assert np.linalg.norm(off.mean(axis=0)) < 0.5 * length.mean()
    assert set(p.rigid_root_markers()) == {0, 1, 2}  # only the fixed pelvis, chest and head stay rigid


def test_rigid_torso_keeps_the_shoulder_and_hip_markers_at_their_centres(puppet):
    a = random_puppet(puppet, np.random.default_rng(3), rigid_torso=True)
    b = random_puppet(puppet, np.random.default_rng(3))
    assert a.rigid_root_markers() == puppet.rigid_root_markers()
    moved = [m for m in range(15) if not np.array_equal(a.marker_offsets_m[m], b.marker_offsets_m[m])]
    assert [a.marker_names[m] for m in moved] == ["l_shoulder", "r_shoulder", "l_hip", "r_hip"]
    assert np.array_equal(a.bone_offsets_m, b.bone_offsets_m)


def test_zero_spread_and_offset_give_the_template(puppet, rng):
    p = random_puppet(puppet, rng, spread=0.0, marker_offset_m=0.0)
    assert np.array_equal(p.bone_offsets_m, puppet.bone_offsets_m) and not p.marker_offsets_m.any()
    with pytest.raises(ValueError, match="spread"):
        random_puppet(puppet, rng, spread=1.5)
    with pytest.raises(ValueError, match="marker_offset_m"):
        random_puppet(puppet, rng, marker_offset_m=-0.01)


def test_a_random_puppet_saves_and_reads_back_exactly(puppet, rng, tmp_path):
    p = random_puppet(puppet, rng, symmetric=False)
    save_puppet(p, tmp_path / "p.toml")
    assert same_puppet(load_puppet(tmp_path / "p.toml"), p)


def test_unknown_focal_lengths_span_the_webcam_range(rng):
    fov = []
    for _ in range(200):
        intr = unknown_focal_intrinsics(rng, 640, 480)
        fov.append(math.degrees(2 * math.atan(320 / intr.K[0, 0])))
        assert intr.K[0, 0] == intr.K[1, 1] and not intr.distorted
    assert 50.0 <= min(fov) < 53.0 and 82.0 < max(fov) <= 85.0
    with pytest.raises(ValueError, match="hfov_deg"):
        unknown_focal_intrinsics(rng, hfov_deg=(80.0, 40.0))


def test_unknown_focal_cameras_frame_the_figure(puppet, rng):
    cams = unknown_focal_cameras(3, rng, height_m=puppet.height_m)
    assert [c.camera_id for c in cams] == ["cam0", "cam1", "cam2"]
    assert len({c.intrinsics.K[0, 0] for c in cams}) == 3
    P = Skeleton(puppet).rest_markers
    for c in cams:
        px = c.intrinsics.project(P @ c.world_view.R_cam_from_root.T + c.world_view.t_cam_from_root)
        assert np.all(np.isfinite(px))
        assert 0.25 * 480 < np.ptp(px[:, 1]) < 0.75 * 480  # the markers span less than the full height


def test_rendered_off_centre_markers_are_detected_at_their_own_centres(puppet, rng):
    p = random_puppet(puppet, rng, marker_offset_m=0.012)
    camera = unknown_focal_intrinsics(rng, 640, 480)
    view = look_at(np.array([0.05, 0.08, 0.55]) * camera.K[0, 0] / 500.0, np.zeros(3))
    pose = random_pose(p, rng, scale=0.3)
    raster = Raster(camera.K, 640, 480)
    truth = render_figure(raster, p, pose, view, camera)
    det = MarkerDetector(default_profile(p), p.marker_names).detect(degrade(raster.colour, rng, CLEAN),
                                                                    predicted_px=truth.projections_px + 1.0)
    seen = truth.visible_fraction >= 0.95
    assert seen.sum() >= 6
    err = np.linalg.norm(det.points_px - truth.projections_px, axis=1)
    assert np.all(err[seen] < 1.0), err[seen]
    # the true centres are the offset ones: the joint centres project several pixels away
    skel = Skeleton(p)
    centres = skel.forward(pose.R_local)[1][skel.marker_joints]
    joint_px = camera.project(centres @ view.R_cam_from_root.T + view.t_cam_from_root)
    away = np.linalg.norm(det.points_px - joint_px, axis=1)
    assert np.median(away[seen]) > 4.0, away[seen]
    # and each marker is drawn at its own radius
    assert np.allclose(truth.radius_px, camera.K[0, 0] * p.marker_radii_m / truth.markers_cam[:, 2])
