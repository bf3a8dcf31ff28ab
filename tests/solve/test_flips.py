"""Per-limb flips of a one-camera fit: cycling reaches the truth, the other limbs stay, missing markers cut the
choices."""

import numpy as np
import pytest

from puppetcam.bench.flips import TOLERANCE, run
from puppetcam.model import Skeleton
from puppetcam.solve import solve
from puppetcam.solve.flips import LimbFlipper, flip_limb, has_depth_choices, limbs
from puppetcam.synth.problems import make_problem


def test_limbs_have_readable_names(puppet):
    assert [lb.name for lb in limbs(puppet)] == ["left arm", "right arm", "left leg", "right leg"]
    arm = limbs(puppet)[0]
    assert [puppet.joints[i].name for i in arm.joints] == ["l_shoulder", "l_elbow", "l_wrist"]


def test_cycling_reaches_the_truth_from_the_first_answer(puppet):
    """Seeded one-camera problems, 0.5 px noise: limb clicks from the first answer reach the right configuration
    (every marker within 5 % of the height) in nearly all of them, and never need more than 3 per limb."""
    rows, summary = run(puppet, n=20, seed=4)
    assert summary["first_right"] < 0.5  # the first answer alone is usually wrong: the flips matter
    assert summary["reached"] >= 0.9
    assert summary["clicks_worst"] <= 3 * 4
    assert all(r["clicks"] is None or r["clicks"] <= 3 * r["limbs_clicked"] for r in rows)
    # the picker: one click per limb that is off when the nearest drawing is the right one, never more than cycling
    assert summary["picker_reached"] >= 0.9
    assert summary["picker_clicks_worst"] <= 4
    assert all(r["picker_clicks"] is None or r["clicks"] is None or r["picker_clicks"] <= r["clicks"] for r in rows)


def test_flipping_one_limb_keeps_the_others(puppet):
    skel = Skeleton(puppet)
    rng = np.random.default_rng(11)
    for _ in range(4):
        pr = make_problem(puppet, rng, n_cameras=1, noise_px=0.5)
        result = solve(puppet, pr.points_px, pr.cameras)
        flipper = LimbFlipper(puppet, pr.points_px, pr.cameras)
        for k, limb in enumerate(flipper.limbs):
            choices = flipper.choices(result)[k]
            flipped = flipper.flip(result, limb.name)
            assert flipped and flipped.method == "flip" and flipped.hypotheses == ()
            _, before = skel.forward(result.pose.R_local)
            _, after = skel.forward(flipped.pose.R_local)
            moved = np.linalg.norm(after - before, axis=1) / puppet.height_m
            others = [i for i in range(len(puppet.joints)) if i not in limb.joints]
            assert moved[others].max() < 0.01, limb.name
            if choices.n_choices > 1 and "no other" not in flipped.message:
                assert moved[list(limb.joints[1:])].max() > 0.02  # it really went somewhere else
                assert flipper.codes(flipped)[k] != choices.code or choices.n_choices == 1


def test_cycle_visits_every_choice_and_comes_back(puppet):
    pr = make_problem(puppet, np.random.default_rng(3), n_cameras=1, noise_px=0.5)
    result = solve(puppet, pr.points_px, pr.cameras)
    flipper = LimbFlipper(puppet, pr.points_px, pr.cameras)
    c = flipper.choices(result)[0]
    assert c.n_choices == 4 and len(c.labels) == 4 and c.reason == ""
    seen, current = set(), result
    for _ in range(c.n_choices):
        seen.add(flipper.codes(current)[0])
        current = flipper.flip(current, 0)
    assert len(seen) >= 3  # a configuration the polish cannot keep (a hinge bent backwards) is skipped
    assert flipper.codes(current)[0] == c.code
    back = flipper.flip(flipper.flip(result, 0), 0, back=True)
    assert np.allclose(Skeleton(puppet).marker_positions(back.pose.R_local),
                       Skeleton(puppet).marker_positions(result.pose.R_local), atol=0.01 * puppet.height_m)


def test_a_missing_marker_gives_fewer_choices(puppet):
    pr = make_problem(puppet, np.random.default_rng(3), n_cameras=1, noise_px=0.5)
    pts = pr.points_px.copy()
    pts[0, puppet.marker_names.index("l_wrist")] = np.nan
    result = solve(puppet, pts, pr.cameras)
    flipper = LimbFlipper(puppet, pts, pr.cameras)
    arm = flipper.choices(result)[0]
    assert arm.n_choices == 2 and "l_wrist not seen" in arm.reason
    pts[0, puppet.marker_names.index("l_elbow")] = np.nan
    result = solve(puppet, pts, pr.cameras)
    flipper = LimbFlipper(puppet, pts, pr.cameras)
    arm = flipper.choices(result)[0]
    assert arm.n_choices == 1 and "l_elbow not seen" in arm.reason
    same = flipper.flip(result, 0)
    assert "no other depth configuration fits" in same.message


def test_a_second_camera_measures_the_depth(puppet):
    pr = make_problem(puppet, np.random.default_rng(8), n_cameras=2, noise_px=0.5)
    result = solve(puppet, pr.points_px, pr.cameras)
    flipper = LimbFlipper(puppet, pr.points_px, pr.cameras)
    for c in flipper.choices(result):
        seen_by_both = all(np.isfinite(pr.points_px[:, m, 0]).all() for m in c.limb.markers)
        if seen_by_both:
            assert c.n_choices == 1 and "seen by 2 cameras" in c.reason


def test_without_a_marker_one_camera_sees_every_code_is_zero(puppet):
    """The shortcut the solver process takes per frame agrees with the flipper: no marker seen by exactly one
    camera means one configuration per limb; one such marker gives its limb a choice again."""
    rng = np.random.default_rng(7)
    for _ in range(6):
        p = make_problem(puppet, rng, n_cameras=2, noise_px=0.5)
        pts = p.points_px.copy()
        pts[:, rng.choice(pts.shape[1], 3, replace=False)] = np.nan  # hidden from both cameras
        result = solve(puppet, pts, p.cameras)
        assert not has_depth_choices(pts)
        assert LimbFlipper(puppet, pts, p.cameras).codes(result) == (0,) * len(limbs(puppet))
    seen = int(np.flatnonzero(np.isfinite(pts[:, :, 0]).all(axis=0))[-1])
    pts[1, seen] = np.nan  # now only camera 0 sees it
    assert has_depth_choices(pts)


def test_bad_arguments_are_named(puppet):
    pr = make_problem(puppet, np.random.default_rng(3), n_cameras=1)
    result = solve(puppet, pr.points_px, pr.cameras)
    flipper = LimbFlipper(puppet, pr.points_px, pr.cameras)
    with pytest.raises(ValueError, match="left arm"):
        flipper.flip(result, "tail")
    with pytest.raises(ValueError, match="code for 'left arm'"):
        flipper.flip(result, 0, to=9)
    with pytest.raises(ValueError, match="one code per limb"):
        flipper.configure(result, (0, 0))
    with pytest.raises(ValueError, match="SolveResult"):
        flipper.choices(None)
    assert flip_limb(puppet, pr.points_px, pr.cameras, result, "right leg")
    assert TOLERANCE == 0.05
