"""BVH reading and retargeting the CMU walk onto the puppet."""

import numpy as np
import pytest
from synth_helpers import CMU_WALK, TINY_BVH

from puppetcam import FileFormatError
from puppetcam.model.kinematics import Skeleton, angles_from_pose
from puppetcam.synth.bvh_motion import load_bvh
from puppetcam.synth.motion import keyframe_motion
from puppetcam.synth.retarget import CMU_LIMBS, _resample, retarget_bvh


def test_tiny_bvh_forward_kinematics(tmp_path):
    path = tmp_path / "tiny.bvh"
    path.write_text(TINY_BVH)
    bvh = load_bvh(path)
    assert bvh.names == ("Hips", "LeftUpLeg", "LeftUpLeg_end") and list(bvh.parent) == [-1, 0, 1]
    R, P = bvh.world()
    np.testing.assert_allclose(P[0, 2], [1.0, 5.0, 0.0])
    # frame 1: root moved by x+1 and turned 90 deg about z; the leg then turned 90 deg about z too
    np.testing.assert_allclose(P[1, 1], [2.0, 11.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(P[1, 2], [2.0, 15.0, 0.0], atol=1e-9)


@pytest.mark.parametrize("text, where", [
    (TINY_BVH.replace("Frames: 2", "Frames: 5"), "MOTION"),
    (TINY_BVH.replace("OFFSET 1 -1 0", "OFFSET 1 x 0"), "line 8"),
    (TINY_BVH.replace("Xrotation\n  JOINT", "Wrotation\n  JOINT"), "line 5"),
    (TINY_BVH.split("MOTION")[0], "MOTION"),
])
def test_malformed_bvh(tmp_path, text, where):
    path = tmp_path / "bad.bvh"
    path.write_text(text)
    with pytest.raises(FileFormatError, match=where):
        load_bvh(path)


needs_walk = pytest.mark.skipif(not CMU_WALK.is_file(), reason="the CMU clip is not on this machine")


@needs_walk
def test_walk_retargets_within_limits_and_follows_the_limbs(puppet):
    bvh = load_bvh(CMU_WALK)
    assert bvh.frames == 343
    motion = retarget_bvh(puppet, bvh, fps=30.0)
    assert motion.frames == 86
    lo = np.concatenate([j.limits[:, 0] for j in puppet.joints if j.n_dof])
    hi = np.concatenate([j.limits[:, 1] for j in puppet.joints if j.n_dof])
    angles = np.array([angles_from_pose(puppet, p) for p in motion.poses])
    assert np.all(angles >= lo - 1e-6) and np.all(angles <= hi + 1e-6)
    knee = [k for k, j in enumerate(puppet.joints) if j.dof == "hinge" and "knee" in j.name]
    assert np.degrees(angles[:, [sum(puppet.joints[i].n_dof for i in range(k)) for k in knee]].max()) > 40  # knees bend
    # limb directions in the root frame follow the human's
    _, P = bvh.world()
    P = _resample(P, 120.0, 30.0, 1.0)
    skel = Skeleton(puppet)
    worst = 0.0
    for f in range(0, motion.frames, 5):
        o = skel.forward(motion.poses[f].R_local)[1]
        for name, (a, b, c) in CMU_LIMBS.items():
            i = puppet.index(name)
            ch = puppet.children(i)[0]
            for (x, y, hx, hy) in ((i, ch, a, b), (ch, puppet.children(ch)[0], b, c)):
                d1 = (o[y] - o[x]) / np.linalg.norm(o[y] - o[x])
                d2 = motion.R_world_from_root[f].T @ (P[f, bvh.index(hy)] - P[f, bvh.index(hx)])
                worst = max(worst, np.degrees(np.arccos(np.clip(d1 @ d2 / np.linalg.norm(d2), -1, 1))))
    assert worst < 5.0
    assert np.abs(motion.t_world_from_root).max() < 0.05  # in place


def test_keyframe_motion_holds_and_moves(puppet, rng):
    motion = keyframe_motion(puppet, rng, keys=3, hold_s=0.5, move_s=0.3, fps=20.0)
    assert motion.frames == 3 * 10 + 2 * 6
    a = np.array([angles_from_pose(puppet, p) for p in motion.poses])
    assert np.allclose(a[0], a[9]) and not np.allclose(a[9], a[16])  # a hold, then a move
    assert any(h is not None for h in motion.hands) and motion.hands[0] is None
