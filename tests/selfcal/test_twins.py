"""A hinged limb's mirror twin: the geometry of the turn, and a drawn session whose fit settled on the wrong side
of an elbow, turned back by it."""

import numpy as np

from puppetcam.model import default_intrinsics, default_puppet
from puppetcam.selfcal import SelfcalOptions, calibrate_puppet
from puppetcam.selfcal import calibrate as calibrate_module
from puppetcam.selfcal.bundle import new_frame_state
from puppetcam.selfcal.compare import canonical_geometry
from puppetcam.selfcal.layout import make_layout
from puppetcam.selfcal.residuals import Kinematics, Shared
from puppetcam.selfcal.twins import hinge_twins, mirrored, walking_back
from puppetcam.synth.problems import random_pose
from puppetcam.synth.selfcal import rendered_session, selfcal_session

BASE = default_puppet()


def _random_state(rng, layout, frames=6):
    mo = []
    for m, basis in enumerate(layout.marker_basis):
        mo.append(basis @ (basis.T @ rng.uniform(-0.012, 0.012, 3)))  # within what the layout frees
    lengths = np.array([layout.template_length[j[0]] for j in layout.bone_joints]) * rng.uniform(0.8, 1.2)
    shared = Shared(lengths, np.array(mo), np.array([500.0]), np.array([[320.0, 240.0]]), np.zeros(1),
                    np.eye(3)[None], np.zeros((1, 3)))
    states = []
    for _ in range(frames):
        pose = random_pose(BASE, rng, scale=0.7)
        states.append(new_frame_state(len(BASE.joints), pose.R_local, pose.hinge_angle, np.eye(3)[None],
                                      np.zeros((1, 3))))
    return shared, states


def test_each_twin_negates_its_limbs_lateral_marker_parts_and_keeps_them_in_place(rng):
    layout = make_layout(BASE, 1)
    kin = Kinematics(layout)
    twins = hinge_twins(layout)
    assert sorted(BASE.joints[t.hinge].name for t in twins) == ["l_elbow", "l_knee", "r_elbow", "r_knee"]
    shared, states = _random_state(rng, layout)
    for twin in twins:
        rows = list(twin.rows)
        hinge = BASE.joints[twin.hinge].name
        end = {"elbow": "wrist", "knee": "ankle"}[hinge[2:]]
        assert {BASE.joints[layout.marker_joint[r]].name for r in rows} == {hinge, hinge[:2] + end}
        tw_shared, tw_states = mirrored(kin, twin, shared, states)
        a = twin.axis
        np.testing.assert_allclose(tw_shared.marker_offset[rows] @ a, -(shared.marker_offset[rows] @ a))
        np.testing.assert_allclose(tw_shared.marker_offset[rows] - np.outer(tw_shared.marker_offset[rows] @ a, a),
                                   shared.marker_offset[rows] - np.outer(shared.marker_offset[rows] @ a, a))
        others = [m for m in range(len(layout.marker_joint)) if m not in rows]
        np.testing.assert_array_equal(tw_shared.marker_offset[others], shared.marker_offset[others])
        below_ball = [m for m in others if layout.marker_joint[m] == twin.ball]
        for before, after in zip(states, tw_states):
            P0 = kin.markers(shared, before.R_local)[2]
            P1 = kin.markers(tw_shared, after.R_local)[2]
            # the limb's markers stay where they were (the turned limb is the mirror image's congruent twin) ...
            np.testing.assert_allclose(P1[rows], P0[rows], atol=1e-9)
            # ... and so does everything not carried by the ball joint; the ball's own marker turns with it
            rest = [m for m in others if m not in below_ball]
            np.testing.assert_allclose(P1[rest], P0[rest], atol=1e-12)
    # the inputs are left as they were
    offsets, poses = shared.marker_offset.copy(), [st.R_local.copy() for st in states]
    mirrored(kin, twins[0], shared, states)
    np.testing.assert_array_equal(shared.marker_offset, offsets)
    assert all(np.array_equal(st.R_local, R) for st, R in zip(states, poses))


def test_a_twins_fit_is_abandoned_once_it_is_half_way_back(rng):
    layout = make_layout(BASE, 1)
    kin = Kinematics(layout)
    shared, states = _random_state(rng, layout)
    twin = hinge_twins(layout)[0]
    tw_shared, _ = mirrored(kin, twin, shared, states)
    back = walking_back(twin, shared.marker_offset, tw_shared.marker_offset)
    for share, expected in ((1.0, False), (0.6, False), (0.4, True), (0.0, True), (-0.5, True)):
        mix = tw_shared.copy()
        mix.marker_offset = share * tw_shared.marker_offset + (1 - share) * shared.marker_offset
        assert back(mix) is expected, share


def test_a_drawn_session_fit_on_the_wrong_side_of_an_elbow_is_turned_back(monkeypatch):
    # drawn seed 2004, 20 frame-sets of 2 cameras (bench selfcal --rendered): without the twins the left forearm's
    # two markers settle 15 and 16 mm off, confidently (standard deviations 1.4-1.6 mm), and the upper arm 1.25 % of
    # the height long; the mirror twin of the left elbow fits the images better (measured: cost 279.0 against 288.2)
    g = selfcal_session(BASE, np.random.default_rng(2004), frame_sets=20, cameras=2, shots=1, noise_px=0.5)
    s = rendered_session(g, np.random.default_rng([2004, 9]))
    truth, H = s.truth, s.truth.height_m
    layout = make_layout(BASE, 2)
    L_true, m_true = canonical_geometry(layout, np.linalg.norm(truth.bone_offsets_m, axis=1),
                                        np.array([j.marker_offset_m for j in truth.joints]))
    guess = [default_intrinsics(c.width, c.height) for c in s.cameras]
    elbow, wrist = BASE.index("l_elbow"), BASE.index("l_wrist")

    def errors(res):
        bone = abs(res.bone_length_m[elbow] - L_true[elbow]) / H * 100
        marker = np.linalg.norm(res.marker_offset_m[[elbow, wrist]] - m_true[[elbow, wrist]], axis=1) * 0.30 / H
        return bone, marker * 1000

    res = calibrate_puppet(BASE, s.points, guess, options=SelfcalOptions(height_m=H), coverage=s.coverage)
    bone, marker = errors(res)
    assert bone < 0.5 and marker.max() < 7.0, (bone, marker)  # measured 0.1 % and 4.5 mm
    monkeypatch.setattr(calibrate_module, "hinge_twins", lambda layout: ())
    res = calibrate_puppet(BASE, s.points, guess, options=SelfcalOptions(height_m=H), coverage=s.coverage)
    bone, marker = errors(res)
    assert bone > 1.0 and marker.min() > 10.0, (bone, marker)  # the wrong side: 1.25 % and 15-16 mm
