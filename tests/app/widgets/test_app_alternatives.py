"""The one-camera alternatives picture: a thumbnail per hypothesis, the flipped limbs named against the
synthetic truth, picking by mouse and keyboard, Capture keying the pick; hidden with two cameras."""

import math
from dataclasses import replace

import numpy as np
import pytest
from PyQt6.QtCore import Qt

from app.widgets.alternatives import AlternativesView, differing_joints, flipped_names, hypothesis_joints
from app.widgets.status_panel import StatusPanel
from app.threads.capture_worker import Packet
from app_helpers import make_window, mouse
from puppetcam.capture import CameraStatus
from puppetcam.model import Skeleton, default_puppet
from puppetcam.model.kinematics import pose_from_angles
from puppetcam.pipeline import FrameFit
from puppetcam.solve import SolverOptions, solve
from puppetcam.synth.problems import look_at, pinhole, project_points
from puppetcam.timeline import root_placement_from_view


def _truth_pose(puppet):
    """Left forearm bent toward the camera, right arm raised away from it, right knee bent."""
    angles = np.zeros(puppet.n_internal)
    angles[3], angles[5], angles[15] = 1.2, -0.9, 1.0
    return pose_from_angles(puppet, angles)


def _views(puppet, n):
    h = puppet.height_m
    positions = [[0.25 * h, 0.3 * h, 4 * h], [4 * h, 0.2 * h, 0.5 * h]]
    return [look_at(x, [0.0, 0.0, 0.0]) for x in positions[:n]]


@pytest.fixture(scope="module")
def problem():
    """A posed figure seen by one camera (exact pixels: the truth is then one of the alternatives), solved:
    (puppet, truth pose, view, camera, FrameFit)."""
    puppet = default_puppet()
    pose, cam, (view,) = _truth_pose(puppet), pinhole(), _views(puppet, 1)
    px = project_points(puppet, pose, [view], [cam])
    # ranked by the limits alone, as when this test was written: the pose prior ranks this hand-made pose's
    # truth 10th of 16 (its raised arm is likelier forward), and these tests are about drawing and captions
    result = solve(puppet, px, [cam], options=SolverOptions(pose_prior=False))
    assert result and len(result.hypotheses) >= 2
    return puppet, pose, view, cam, FrameFit(4, 0.5, px, result, False)


def _packet(fit, cameras, ids):
    status = tuple(CameraStatus(c, "ok", "", 10, 0, 0, 0) for c in ids)
    return Packet(fit.index, fit.time_s, (None,) * len(ids), fit, status, math.nan, tuple(cameras), tuple(ids), 0)


def _pixels(image, rect):
    crop = image.copy(rect.toRect())
    ptr = crop.constBits()
    ptr.setsize(crop.sizeInBytes())
    return np.frombuffer(ptr, np.uint8).copy()


def test_one_thumbnail_per_hypothesis_each_drawn_differently(qtbot, problem):
    puppet, _, _, cam, fit = problem
    panel = StatusPanel(puppet)
    qtbot.addWidget(panel)
    panel.resize(420, 900)
    panel.show()
    panel.show_packet(_packet(fit, [cam], ["cam0"]))
    view = panel.alternatives
    n = len(fit.result.hypotheses)
    assert view.isVisible() and panel.alternatives_label.isVisible()
    assert panel.alternatives_label.text() == "alternative poses (one camera)"
    assert len(view.joints) == len(view.captions) == n
    assert view.captions[0] == (f"1: {fit.result.hypotheses[0].rms_px:.2f} px", "best")
    image = view.grab().toImage()
    drawings = [_pixels(image, view.figure_rect(k)) for k in range(n)]
    for a in range(n):
        for b in range(a + 1, n):
            assert not np.array_equal(drawings[a], drawings[b]), (a, b)
    # the same hypotheses again (the 5 Hz refresh): nothing to redraw
    assert not view.set_hypotheses(fit.result.hypotheses)
    assert not view.set_hypotheses(tuple(fit.result.hypotheses))


def test_captions_name_the_limbs_flipped_in_depth_against_the_truth(qtbot, problem):
    puppet, pose, view, cam, fit = problem
    skeleton = Skeleton(puppet)
    R, t = root_placement_from_view(view)
    truth = skeleton.forward(pose.R_local)[1] @ R.T + t  # camera frame, y up
    joints = hypothesis_joints(skeleton, fit.result.hypotheses)
    error = [np.linalg.norm(j - truth, axis=1).max() for j in joints]
    k_true = int(np.argmin(error))
    assert error[k_true] < 0.01 * puppet.height_m  # the truth is one of the alternatives
    # show them with the true one first: every caption then names where that alternative departs from the truth
    order = [k_true] + [k for k in range(len(joints)) if k != k_true]
    widget = AlternativesView(puppet)
    qtbot.addWidget(widget)
    widget.set_hypotheses(tuple(fit.result.hypotheses[k] for k in order))
    flips_seen = set()
    for shown, k in enumerate(order[1:], start=1):
        off = np.linalg.norm(joints[k] - truth, axis=1) > 0.02 * puppet.height_m
        named = widget.captions[shown][1].split(", ")
        top = [puppet.joints[i].name for i in np.flatnonzero(off) if not off[puppet.joints[i].parent]]
        assert named == top and top, (k, named, top)
        assert set(widget.moved[shown]) == set(np.flatnonzero(off))
        for i in np.flatnonzero(off):  # mirrored in depth: the same pixel, another distance from the camera
            assert not puppet.rigid_joints()[i]
            a, b = joints[k][i], truth[i]
            assert np.allclose(a[:2] / a[2], b[:2] / b[2], atol=0.01)
            assert abs(a[2] - b[2]) > 0.02 * puppet.height_m
        flips_seen.update(top)
    assert {"l_elbow", "r_elbow"} <= flips_seen


def test_flipped_names_a_forearm_or_a_whole_arm():
    puppet = default_puppet()
    skeleton = Skeleton(puppet)
    base = pose_from_angles(puppet, np.zeros(puppet.n_internal))
    joints = skeleton.forward(base.R_local)[1]
    for joint, changed, named in (("l_elbow", 3, "l_wrist"), ("l_shoulder", 1, "l_elbow")):
        angles = np.zeros(puppet.n_internal)
        angles[changed] = 1.0
        bent = skeleton.forward(pose_from_angles(puppet, angles).R_local)[1]
        moved = differing_joints(bent, joints, puppet.height_m)
        assert flipped_names(puppet, moved) == [named], joint
    assert flipped_names(puppet, range(len(puppet.joints))) == ["whole figure"]


def test_clicking_or_keys_pick_and_capture_keys_the_pick(qtbot, tmp_path, problem):
    puppet, _, _, cam, fit = problem
    window = make_window(qtbot, tmp_path, start=False)
    packet = _packet(fit, [cam], ["cam0"])
    window.packet = packet
    panel = window.status_panel
    panel.show_packet(packet)
    view = panel.alternatives
    picked = []
    panel.hypothesis_chosen.connect(picked.append)
    assert picked == [] and panel.chosen == 0  # filled by code: no signal
    centre = view.cell_rect(1).center()
    mouse(view, "press", centre.x(), centre.y())
    assert picked == [1] and panel.chosen == 1 and window.hypothesis == 1
    panel.show_packet(replace(packet, fit=replace(fit, index=5)))
    assert panel.chosen == 1  # the pick survives the next frame
    assert window.capture_key()
    key = window.document.project.timeline[0]
    h1, h0 = fit.result.hypotheses[1].pose, fit.result.hypotheses[0].pose
    assert np.allclose(key.pose.R_local, h1.R_local, atol=1e-9)
    assert not np.allclose(key.pose.R_local, h0.R_local, atol=1e-3)
    qtbot.keyClick(view, Qt.Key.Key_3)
    assert panel.chosen == 2
    qtbot.keyClick(view, Qt.Key.Key_Right)
    qtbot.keyClick(view, Qt.Key.Key_Down)  # past the last one: stays on the last
    assert panel.chosen == min(2 + 1 + 4, len(view.joints) - 1)
    assert picked[:2] == [1, 2]
    assert window.view_state.hypothesis == panel.chosen  # the pick lives in the window's view state
    window.view_state.hypothesis = 1  # a script (or a shortcut elsewhere) picks: the panel shows it, Capture keys it
    assert panel.chosen == 1 and window.hypothesis == 1


def test_two_cameras_hide_the_alternatives(qtbot):
    puppet = default_puppet()
    pose, views = _truth_pose(puppet), _views(puppet, 2)
    cams = [pinhole(), pinhole()]
    result = solve(puppet, project_points(puppet, pose, views, cams), cams)
    assert result and len(result.hypotheses) <= 1
    panel = StatusPanel(puppet)
    qtbot.addWidget(panel)
    panel.show()
    panel.show_packet(_packet(FrameFit(1, 0.0, np.zeros((2, 15, 2)), result, False), cams, ["cam0", "cam1"]))
    assert not panel.alternatives.isVisible() and not panel.alternatives_label.isVisible()
    assert panel.chosen == 0
