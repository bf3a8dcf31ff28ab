"""The app's shot mode on the bundled sample: take shots, see them, key them, undo; bad shots refused."""

from dataclasses import replace

import cv2
import numpy as np
import pytest

from app_helpers import make_window, wait_for_fit
from puppetcam.data import sample_session
from puppetcam.model import default_intrinsics
from puppetcam.pipeline.sources import SourceSpec
from puppetcam.shots import Shot, ShotSet
from puppetcam.synth.shots import orbit_shots


def one_camera():
    folder = sample_session("keyframes")
    return SourceSpec(paths=(str(folder / "cam0.avi"),), calibrations=(str(folder / "cam0.calib.yaml"),))


def held_frame(qtbot, window):
    """Pause on a frame with a usable fit: the shots are of one held pose."""
    wait_for_fit(qtbot, window)
    window.worker.set_paused(True)
    qtbot.wait(150)
    wait_for_fit(qtbot, window)
    return window.packet


def test_two_cameras_shots_key_with_their_shots_and_undo(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path)
    packet = held_frame(qtbot, window)
    strip = window.status_panel.shots
    assert not strip.key_button.isEnabled()
    window.actions["add_shot"].trigger()  # Shift+Space
    shots = window.view_state.shots
    assert shots is not None and shots.camera_ids == ("cam0", "cam1")
    for c, s in enumerate(shots):
        assert not s.source.live and s.source.path.endswith(f"cam{c}.avi") and s.source.frame == packet.frames[c]
        assert np.array_equal(s.points_px, packet.fit.points_px[c], equal_nan=True)
    assert len(strip.thumbnails.rects()) == 2 and strip.key_button.isEnabled()
    paints = strip.thumbnails.paints
    strip.thumbnails.repaint()
    assert strip.thumbnails.paints > paints
    assert window.shot_mode.out and window.shot_mode.joint is not None  # the joint fit with the live frame
    assert strip.advice.text().startswith("2 shots with the live frame: ")
    assert window.view3d.live is not None and np.isfinite(window.view3d.live).all()
    tl = window.document.project.timeline
    window.actions["capture"].trigger()  # Space keys the shots
    assert len(tl) == 1 and tl[0].shots == shots and np.isfinite(tl[0].rms_px)
    assert window.view_state.shots is None and not strip.key_button.isEnabled()
    assert any("from 2 shots" in m for m in window.messages)
    # the shots name their frames rightly: detected again from the files, the markers land where they were
    from puppetcam.pipeline.reshoot import redetect_shots
    again = redetect_shots(window.document.project.puppet, tl[0].shots)
    for a, b in zip(again, shots):
        both = np.isfinite(a.points_px[:, 0]) & np.isfinite(b.points_px[:, 0])
        assert both.sum() >= 10 and np.abs(a.points_px[both] - b.points_px[both]).max() < 1.5
    window.actions["undo"].trigger()
    assert len(tl) == 0 and window.view_state.shots is None  # undo removes the key; the shots stay gone


def test_one_camera_advice_then_key(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, spec=one_camera())
    held_frame(qtbot, window)
    assert window.add_shot()
    out = window.shot_mode.out
    assert out.single_view and len(window.view_state.shots) == 1
    advice = window.shot_mode.advice
    assert advice.helps  # one place, twice: every seen limb still open in depth
    text = window.status_panel.shots.advice.text()
    assert "still ambiguous in depth" in text and "camera turned ~45 degrees to" in text
    assert advice.side in ("left", "right", "either") and advice.turn_deg == 45
    assert window.add_shot()  # the same camera again (it did not move): still a valid set
    assert len(window.view_state.shots) == 2
    window.capture_key()
    key = window.document.project.timeline[0]
    assert len(key.shots) == 2 and key.shots.camera_ids == ("cam0", "cam0")


def test_escape_clears_the_shots_without_a_key(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path)
    held_frame(qtbot, window)
    window.add_shot()
    window.actions["clear_shots"].trigger()
    assert window.view_state.shots is None and len(window.document.project.timeline) == 0
    assert window.status_panel.shots.advice.text() == ""


def test_a_shot_removed_from_the_strip(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path)
    held_frame(qtbot, window)
    window.add_shot()
    thumbs = window.status_panel.shots.thumbnails
    thumbs.selected = 0
    from PyQt6.QtCore import Qt
    qtbot.keyClick(thumbs, Qt.Key.Key_Delete)
    assert window.view_state.shots.camera_ids == ("cam1",)
    thumbs.remove(0)
    assert window.view_state.shots is None


def test_a_shot_without_markers_is_refused(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path)
    packet = held_frame(qtbot, window)
    blind = replace(packet.fit, points_px=np.full_like(packet.fit.points_px, np.nan))
    window.packet = replace(packet, fit=blind)
    assert not window.add_shot()
    assert window.answers.warnings[-1][0] == "Cannot take a shot"
    assert "No camera sees a marker" in window.answers.warnings[-1][1]
    assert window.view_state.shots is None


def test_shots_of_cameras_with_other_image_sizes(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path)
    packet = held_frame(qtbot, window)
    # another camera at half the size, seeing what cam0 sees: accepted and fitted with the others
    small = Shot(packet.fit.points_px[0] / 2, "small", default_intrinsics(320, 240))
    window.view_state.shots = ShotSet((small,))
    assert window.add_shot()
    assert window.view_state.shots.camera_ids == ("small", "cam0", "cam1") and window.shot_mode.out
    # cam0 itself at another size: the set refuses it, and says why
    window.view_state.shots = ShotSet((small.replace(camera_id="cam0"),))
    assert not window.add_shot()
    title, text = window.answers.warnings[-1]
    assert title == "Cannot take a shot" and "camera 'cam0'" in text and "320x240" in text
    assert len(window.view_state.shots) == 1


def test_live_cameras_keep_the_frame_itself(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, opener=SourceSpec.sample().open)  # no spec: frames not from files
    packet = held_frame(qtbot, window)
    window.add_shot()
    s = window.view_state.shots[0]
    assert s.source.live
    image = cv2.imdecode(np.frombuffer(s.source.image, np.uint8), cv2.IMREAD_COLOR)
    assert np.array_equal(image, packet.images[0])  # PNG: the same pixels, detected again the same


@pytest.mark.parametrize("yes", [True, False])
def test_a_moved_pose_is_reported_and_asked_about(qtbot, tmp_path, yes):
    window = make_window(qtbot, tmp_path, yes=yes)
    held_frame(qtbot, window)
    puppet = window.document.project.puppet
    synthetic = orbit_shots(puppet, np.random.default_rng(1), n_shots=3, spacing_deg=45, move_fraction=0.1,
                            camera_id="orbit")
    window.view_state.shots = synthetic.shot_set
    held = window.status_panel.shots.held.text()
    assert synthetic.moved_before == 1  # the limb moved after the first shot
    assert "the puppet moved between shots 1 and 2" in held
    made = window.capture_key()
    assert window.answers.questions[-1][0] == "Key the shots anyway?"
    tl = window.document.project.timeline
    if yes:
        assert made and tl[0].review.startswith("the puppet moved between shots 1 and 2")
    else:
        assert not made and len(tl) == 0 and window.view_state.shots is not None


def test_the_live_view_shows_the_shots_plus_the_live_frame(qtbot, tmp_path, monkeypatch):
    from app.widgets.view3d import live_joints, result_joints

    window = make_window(qtbot, tmp_path)
    packet = held_frame(qtbot, window)
    puppet, world, skel = window.document.project.puppet, window.document.project.world, window.view3d.skeleton
    live = window.live_fit
    # two shots of the live pose from elsewhere (another camera moved around the puppet)
    synthetic = orbit_shots(puppet, np.random.default_rng(5), n_shots=2, spacing_deg=60, pose=live.result.pose,
                            noise_px=0.3, camera_id="orbit")
    window.view_state.shots = synthetic.shot_set
    mode = window.shot_mode
    mode._solved_at = -np.inf
    mode.on_frame(packet)
    joint, shown = mode.joint, mode.joint_fit
    assert joint and len(joint.views) == 2 + 2  # the shots, then both live cameras
    assert shown.result is joint
    np.testing.assert_array_equal(shown.points_px[:2], synthetic.shot_set.points_px)
    np.testing.assert_array_equal(shown.points_px[2:], live.points_px)
    np.testing.assert_array_equal(window.view3d.live, live_joints(skel, shown, world))
    assert window.status_panel.shots.advice.text().startswith("2 shots with the live frame: ")
    # a live frame no pose fits with the shots: the shots' own joint fit stays in view (placed as before, through
    # the first shot), not the live fit alone
    failed = replace(joint, success=False, pose=None)
    monkeypatch.setattr("app.shot_mode.solve", lambda *a, **k: failed)
    mode._solved_at = -np.inf
    mode.on_frame(packet)
    assert mode.joint is None and mode.joint_fit is None
    kw = dict(R_world_from_cam=world.R_world_from_cam, t_world_from_cam=world.t_world_from_cam)
    np.testing.assert_array_equal(window.view3d.live, result_joints(skel, mode.out.result, **kw))
    assert np.abs(window.view3d.live - live_joints(skel, live, world)).max() > 1e-3 * puppet.height_m
    mode.on_frame(packet)  # between solves too
    np.testing.assert_array_equal(window.view3d.live, result_joints(skel, mode.out.result, **kw))


def test_one_press_of_several_cameras_is_one_moment(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path)
    held_frame(qtbot, window)
    assert window.add_shot() and window.add_shot()
    assert window.view_state.shots.moments == ("1", "1", "2", "2")
    assert window.shot_mode.out  # no rig in the project: free views, still fitted
    assert window.shot_mode.out.blocks.units == ((0,), (1,), (2,), (3,))


def test_keys_are_solved_again_from_their_shots_undoably(qtbot, tmp_path):
    """Key > Re-solve keys from their shots: a key keyed from shots whose points a wrong colour left swapped is
    detected afresh in its frames with the project's colours and solved again, in a thread; the new key goes in
    as one undoable edit, and undo gives the old key back."""
    window = make_window(qtbot, tmp_path)
    held_frame(qtbot, window)
    assert window.add_shot()
    window.capture_key()
    tl = window.document.project.timeline
    names = list(window.document.project.puppet.marker_names)
    a, b = names.index("l_wrist"), names.index("r_wrist")
    swap = np.arange(len(names))
    swap[[a, b]] = swap[[b, a]]
    stale = tl[0].replace(shots=ShotSet(tuple(s.replace(points_px=s.points_px[swap]) for s in tl[0].shots)))
    from app.undo import push
    from puppetcam.timeline import ReplaceKey

    push(window.document.undo, tl, ReplaceKey(0, stale))
    window.stop_capture()  # the re-solve reads the frames from the files, not from the cameras

    window.actions["resolve_shots"].trigger()
    assert window.resolve_job is not None
    qtbot.waitUntil(lambda: window.resolve_job is None, timeout=60000)
    assert any("1 key(s) re-solved" in m for m in window.messages), window.messages
    new = tl[0]
    assert new is not stale and new.shots is not None
    for s_new, s_old in zip(new.shots, stale.shots):  # the wrists found where their own colours are
        assert np.allclose(s_new.points_px[a], s_old.points_px[b], atol=1.5, equal_nan=True)
    assert window.document.undo.undoText().startswith("re-solve 1 key")
    window.actions["undo"].trigger()
    assert tl[0] == stale


def test_re_solving_without_keys_from_shots_says_why(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, start=False)
    assert window.actions["resolve_shots"].isEnabled()
    window.actions["resolve_shots"].trigger()
    assert window.resolve_job is None
    assert window.answers.warnings and "No key was made from shots" in window.answers.warnings[-1][1]
