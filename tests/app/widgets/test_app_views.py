"""Camera view, 3D view and status panel on bare models; the fit verdict; the command line."""

import math
from dataclasses import replace

import numpy as np
import pytest
from PyQt6.QtGui import QColor, QImage

from puppetcam.pipeline.fit_keys import chosen_result, key_from_fit
from app.widgets.camera_view import CameraView
from puppetcam.pipeline.review import BAD, GOOD, WARN, assess
from app.widgets.status_panel import StatusPanel
from app.widgets.view3d import View3D
from app.threads.capture_worker import Packet
from app_helpers import mouse, wheel
from puppetcam.capture import CameraStatus
from puppetcam.model import Intrinsics, View, default_puppet, rest_pose
from puppetcam.pipeline import FrameFit
from puppetcam.project import Project
from puppetcam.solve import solve
from puppetcam.timeline import InsertKeys, keyframe_from_pose


@pytest.fixture(scope="module")
def one_camera_fit():
    """A solved one-camera frame of a synthetic posed figure: its FrameFit, with the solver's hypotheses."""
    puppet = default_puppet()
    from puppetcam.model import Skeleton
    cam = Intrinsics(np.array([[600.0, 0, 319.5], [0, 600.0, 239.5], [0, 0, 1]]), np.zeros(5), 640, 480)
    pose = rest_pose(puppet)
    P = Skeleton(puppet).marker_positions(pose.R_local)
    view = View(np.diag([1.0, -1.0, -1.0]), np.array([0.0, 0.0, 4 * puppet.height_m]))
    px = cam.project(P @ view.R_cam_from_root.T + view.t_cam_from_root)[None]
    result = solve(puppet, px, [cam])
    return puppet, cam, FrameFit(7, 0.25, px, result, not result, "" if result else result.message)


def _status(state="ok", reason=""):
    return CameraStatus("cam0", state, reason, 10, 0, 2, 0)


def test_camera_view_paints_the_picture_and_zooms_and_pans(qtbot):
    view = CameraView("cam0")
    qtbot.addWidget(view)
    view.resize(640, 500)
    view.show()
    img = QImage(640, 480, QImage.Format.Format_RGB888)
    img.fill(QColor(0, 200, 0))
    view.set_picture(img, _status(), 0.004)
    assert "dropped 2" in view.caption and "skew 4.0 ms" in view.caption
    shot = view.grab().toImage()
    assert shot.pixelColor(320, 240).green() > 150  # the frame is painted
    rect = view.image_rect()
    wheel(view, 100, 100)
    assert view.zoom > 1.0
    grown = view.image_rect()
    assert grown.width() > rect.width()
    mouse(view, "press", 300, 200)
    mouse(view, "move", 340, 230)
    mouse(view, "release", 340, 230)
    assert view.image_rect().left() == pytest.approx(grown.left() + 40)
    view.set_picture(None, _status("disconnected", "read failed"))
    assert view.image is img and "disconnected" in view.fault
    assert view.grab().toImage().pixelColor(5, 5).red() > 120  # the red fault banner


def test_view3d_shows_the_key_under_the_playhead_onion_skin_orbit_and_zoom(qtbot):
    project = Project.for_puppet(default_puppet())
    puppet = project.puppet
    view = View3D(project)
    qtbot.addWidget(view)
    view.resize(400, 300)
    view.show()
    keys = [keyframe_from_pose(t, rest_pose(puppet), t_world_from_root=[0.1 * t, 0, 0]) for t in range(5)]
    InsertKeys(keys).do(project.timeline)  # the view listens to the timeline
    assert view.key_pose is not None
    view.set_time(2.0)
    assert len(view.onion) == 4
    assert view.key_pose[0, 0] == pytest.approx(0.2)
    px = view.project_points(view.key_pose)
    assert np.isfinite(px).all() and (px[:, 0] > 0).all() and (px[:, 0] < 400).all()
    yaw, dist = view.yaw, view.distance
    mouse(view, "press", 100, 100)
    mouse(view, "move", 150, 100)
    mouse(view, "release", 150, 100)
    assert view.yaw != yaw
    wheel(view, 200, 150)
    assert view.distance < dist
    view.perspective = False
    assert np.isfinite(view.project_points(view.key_pose)).all()
    img = view.grab().toImage()
    assert not img.isNull()
    view.detach()


def test_fit_verdicts(one_camera_fit):
    puppet, cam, fit = one_camera_fit
    assert assess(None, puppet).level == BAD
    failed = FrameFit(1, 0.0, fit.points_px, None, True, "no marker found")
    verdict = assess(failed, puppet)
    assert verdict.level == BAD and "no marker found" in verdict.text
    clean = replace(fit, result=replace(fit.result, hypotheses=(), joint_std_deg=np.zeros(len(puppet.joints))))
    assert assess(clean, puppet).level == GOOD
    pts = fit.points_px.copy()
    pts[0, 3] = np.nan
    missing = assess(replace(clean, points_px=pts), puppet)
    assert missing.level == WARN and puppet.marker_names[3] in missing.text
    poor = assess(replace(clean, result=replace(clean.result, rms_px=5.0)), puppet)
    assert poor.level == WARN and "RMS 5.00" in poor.text


def test_one_camera_alternatives_are_shown_and_the_pick_is_keyed(qtbot, one_camera_fit):
    puppet, cam, fit = one_camera_fit
    assert len(fit.result.hypotheses) > 1  # one camera: mirror twins
    panel = StatusPanel(puppet)
    qtbot.addWidget(panel)
    packet = Packet(7, 0.25, (None,), fit, (_status(),), math.nan, (cam,), ("cam0",), 0)
    picked = []
    panel.hypothesis_chosen.connect(picked.append)
    panel.show_packet(packet)
    assert len(panel.alternatives.joints) == len(fit.result.hypotheses)
    assert picked == []  # filled by code: no signal
    panel.alternatives.pick(1)
    assert picked == [1] and panel.chosen == 1
    panel.show_packet(packet)
    assert panel.chosen == 1 and panel.alternatives.chosen == 1  # the pick survives the next frame
    assert chosen_result(fit, 1) is fit.result.hypotheses[1]
    world = Project.for_puppet(puppet).world
    k0 = key_from_fit(fit, 1.0, world, ("cam0",), hypothesis=0)
    k1 = key_from_fit(fit, 1.0, world, ("cam0",), hypothesis=1)
    assert k0.source_frames == (7,) and not np.allclose(k0.q_wxyz, k1.q_wxyz)


def test_cli_has_the_app_command_without_importing_qt_at_import():
    from puppetcam.cli import build_parser
    args = build_parser().parse_args(["app", "--video", "a.avi", "--video", "b.avi", "--sample", "none"])
    assert args.video == ["a.avi", "b.avi"] and callable(args.func)
    from app.cli import build_parser as app_parser
    from app.main import source_spec
    spec = source_spec(app_parser().parse_args(["--video", "a.avi", "--video", "b.avi"]))
    assert spec.paths == ("a.avi", "b.avi")
    assert source_spec(app_parser().parse_args(["--camera", "0"])).devices == (0,)
    with pytest.raises(ValueError):
        source_spec(app_parser().parse_args(["--camera", "0", "--video", "a.avi"]))
    # one definition of the options for both commands
    app_sub = build_parser()._subparsers._group_actions[0].choices["app"]
    assert sorted(a.dest for a in app_sub._actions if a.dest not in ("help", "func")) == \
        sorted(a.dest for a in app_parser()._actions if a.dest != "help")
    with pytest.raises(SystemExit):
        app_parser().parse_args(["--fps", "0"])


def test_the_app_opens_the_bundled_sample_when_given_no_source(qtbot, tmp_path):
    from app.cli import build_parser as app_parser
    from app.main import make_window
    window = make_window(app_parser().parse_args(["--autosave-dir", str(tmp_path), "--no-layout", "--fps", "24"]))
    qtbot.addWidget(window, before_close_func=lambda w: w.stop_capture())
    assert window.spec is not None and window.spec.is_session
    assert window.spec.paths[0].endswith("keyframes")
    assert window.fps == 24.0 and window.layout_keeper.settings is None
    qtbot.waitUntil(lambda: window.packet is not None, timeout=15000)
