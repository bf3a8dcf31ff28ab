"""Tools > Measure the puppet: the wizard opens from the menu, takes held frame-sets from the packets the window
shows (synthetic marker pixels of a random puppet, puppetcam.synth.selfcal), the estimate's uncertainty shrinks
as poses are added, too few poses say so and write nothing, Save and Use writes the files (all or none) and the
project takes the puppet and cameras, with the keys re-solved, undoably."""

import json
from types import SimpleNamespace

import numpy as np
import pytest

from app.dialogs.measure_puppet import MeasurePuppetDialog
from app.widgets.estimate_view import uncertainty_numbers
from app.measure_poses import GUIDE
from app_helpers import make_window
from puppetcam.model import default_intrinsics, default_puppet, load_puppet
from puppetcam.calibration.yaml_io import load_intrinsics
from puppetcam.calibration.rig_file import load_rig
from puppetcam.shots import Shot, ShotSet, solve_shots
from puppetcam.synth.selfcal import selfcal_session
from puppetcam.timeline import InsertKeys, keyframe_from_solve

IDS = ("cam0", "cam1")


@pytest.fixture(scope="module")
def session():
    """12 held poses of a random puppet (off-centre markers) seen by 2 cameras of unknown focal length."""
    return selfcal_session(default_puppet(), np.random.default_rng(2024), frame_sets=12, cameras=2)


def _guesses(session):
    return tuple(default_intrinsics(c.width, c.height) for c in session.cameras)


def _wizard(qtbot, tmp_path):
    window = make_window(qtbot, tmp_path, start=False)
    window.actions["measure_puppet"].trigger()
    dialog = window.measure_puppet
    qtbot.addWidget(dialog)
    return window, dialog


def _settle(qtbot, dialog):
    qtbot.waitUntil(lambda: not dialog.estimating and dialog._job is None, timeout=60000)


def _packet(points, t, cameras, coverage=None):
    return SimpleNamespace(fit=SimpleNamespace(points_px=points, coverage=coverage), time_s=t, cameras=cameras,
                           camera_ids=IDS)


def test_the_wizard_opens_from_the_tools_menu(qtbot, tmp_path):
    window, dialog = _wizard(qtbot, tmp_path)
    assert "Measure the puppet" in [a.text().replace("&", "").rstrip(".") for a in window.menu("&Tools").actions()]
    assert isinstance(dialog, MeasurePuppetDialog) and dialog.isVisible() and not dialog.isModal()
    assert len(dialog.pictures) == len(GUIDE) and dialog.big.guide is GUIDE[0]
    assert "Pose 1 of" in dialog.instruction.text() and not dialog.save_button.isEnabled()
    window.actions["measure_puppet"].trigger()
    assert window.measure_puppet is dialog  # the open one is raised, not a second one
    # the picture of each pose is drawn on the project's puppet: the arms-out pose spreads the wrists
    dialog.big.set_guide(GUIDE[1])
    P = dialog.big.joints()
    names = window.document.project.puppet.joint_names
    assert abs(P[names.index("l_wrist"), 0] - P[names.index("r_wrist"), 0]) > 0.15


def test_held_poses_are_taken_and_the_uncertainty_shrinks(qtbot, tmp_path, session):
    window, dialog = _wizard(qtbot, tmp_path)
    cams = _guesses(session)
    rng = np.random.default_rng(5)
    t = 0.0
    for k, pts in enumerate(session.points[:10]):
        for _ in range(25):  # held for 0.8 s at 30 fps, with a little detection noise
            coverage = np.where(np.isfinite(pts[0, ..., 0]), rng.uniform(0.6, 1.0, pts.shape[1:3]), np.nan)
            window.packet_shown.emit(_packet(pts[0] + rng.normal(0, 0.2, pts[0].shape), t, cams, coverage))
            t += 1 / 30
        assert len(dialog.points) == k + 1  # one take per hold
        assert dialog.guide_index == (k + 1) % len(GUIDE)
        if k + 1 == 5:
            _settle(qtbot, dialog)
            assert dialog.result is not None and dialog.result.n_pose_sets == 5
    _settle(qtbot, dialog)
    first, last = dialog.results[0], dialog.results[-1]
    assert last.n_pose_sets == 10
    assert uncertainty_numbers(last)[0] < uncertainty_numbers(first)[0]  # the bones' median std shrinks
    assert uncertainty_numbers(last)[2] < uncertainty_numbers(first)[2]  # and the focal lengths'
    assert dialog.table.rowCount() == len(last.estimates)
    assert "now 10 poses" in dialog.history.text() and "bone uncertainty after" in dialog.history.text()
    assert dialog.advice.text() and dialog.save_button.isEnabled()
    # the taken frame-set is the hold's mean: nearer the noise-free pixels than one noisy frame
    taken, coverage = dialog.points[0]
    assert np.nanmax(np.abs(taken - session.points[0][0])) < 0.25
    # and its detections' rim coverage, averaged over the hold, goes with it to weigh the points
    seen = np.isfinite(taken[..., 0])
    assert coverage.shape == taken.shape[:2] and np.all(np.abs(coverage[seen] - 0.8) < 0.1)
    assert np.isnan(coverage[~seen]).all()


def test_the_bar_counts_the_poses_solved_then_shows_each_fit_busy(qtbot, tmp_path):
    _, dialog = _wizard(qtbot, tmp_path)
    dialog._on_progress("solving", 2, 5)
    assert (dialog.progress.minimum(), dialog.progress.maximum(), dialog.progress.value()) == (0, 5, 2)
    # a fit's iterations have no known end: a busy bar naming the fit, not a count towards the most it may take
    dialog._on_progress("adjusting: mirror twin of l_knee", 3, 0)
    assert dialog.progress.maximum() == 0
    assert dialog.progress.format() == "adjusting: mirror twin of l_knee, iteration 3"


def test_too_few_poses_say_so_and_write_nothing(qtbot, tmp_path, session):
    window, dialog = _wizard(qtbot, tmp_path)
    for pts in session.points[:3]:
        dialog.take(pts[0], _guesses(session), IDS)
    assert not dialog.estimating  # fewer than MIN_POSE_SETS: no estimate started by itself
    assert "2 more before the first estimate" in dialog.count_label.text()
    dialog.estimate_button.click()
    _settle(qtbot, dialog)
    assert dialog.result is None and "too few poses" in dialog.advice.text()
    assert not dialog.save_button.isEnabled()
    out = tmp_path / "out"
    assert dialog.save_and_use(out / "m.toml") is False
    assert "too few poses" in window.answers.warnings[-1][1]
    assert not out.exists() and window.document.undo.count() == 0


def _project_keys(window, session):
    """Two keys of the template's fits of shot sets of the session's last poses (one shot per camera)."""
    project = window.document.project
    puppet = project.puppet
    keys = []
    for n, pts in enumerate(session.points[-2:]):
        shots = ShotSet(tuple(Shot(pts[0, c], cid, _guesses(session)[c]) for c, cid in enumerate(IDS)))
        keys.append(keyframe_from_solve(float(n), solve_shots(puppet, shots).result).replace(shots=shots))
    window.document.push(InsertKeys(keys))
    return project.timeline.keys


def test_save_and_use_writes_the_files_and_the_project_takes_them_undoably(qtbot, tmp_path, session):
    window, dialog = _wizard(qtbot, tmp_path)
    doc = window.document
    template = doc.project.puppet
    before = _project_keys(window, session)
    for pts in session.points[:10]:
        dialog.take(pts[0], _guesses(session), IDS)
    _settle(qtbot, dialog)
    result = dialog.result
    assert result is not None

    # a save that fails (the rig's file is taken by a folder) changes no file
    out = tmp_path / "out"
    out.mkdir()
    (out / "m.toml").write_text("previous puppet\n")
    (out / "m.rig.json").mkdir()
    assert dialog.save_and_use(out / "m.toml") is False
    assert (out / "m.toml").read_text() == "previous puppet\n"
    assert sorted(p.name for p in out.iterdir()) == ["m.rig.json", "m.toml"]  # no leftovers either
    assert doc.undo.count() == 1 and doc.project.puppet is template  # only the keys' insert
    (out / "m.rig.json").rmdir()

    window.answers.yes = False  # not fixed estimates are asked about first: no, and nothing is written
    assert result.unconstrained and dialog.save_and_use(out / "m.toml") is False
    assert "not fixed" in window.answers.questions[-1][1] and (out / "m.toml").read_text() == "previous puppet\n"
    window.answers.yes = True
    assert dialog.save_and_use(out / "m.toml") is True
    _settle(qtbot, dialog)
    saved = load_puppet(out / "m.toml")
    assert any(saved.off_centre_markers())
    assert np.allclose(saved.bone_offsets_m, result.puppet.bone_offsets_m)
    for c, cid in enumerate(IDS):
        assert load_intrinsics(out / f"m.{cid}.calib.yaml").focal_px == pytest.approx(result.cameras[c].focal_px)
    rig = load_rig(out / "m.rig.json")
    assert rig.reference == "cam0" and np.allclose(rig.cameras[1].R_cam_from_rig, result.R_rig[1])
    project = doc.project
    assert project.puppet.name == saved.name and np.array_equal(project.puppet.bone_offsets_m, saved.bone_offsets_m)
    assert project.puppet_definition["version"] == 2 and project.timeline.puppet is project.puppet
    assert [c.camera_id for c in project.cameras] == list(IDS) and project.rig_reference == "cam0"
    assert project.cameras[1].intrinsics.focal_px == pytest.approx(result.cameras[1].focal_px)
    assert project.cameras[0].calibration_file == str((out / "m.cam0.calib.yaml").resolve())
    after = project.timeline.keys
    # every key with a shot set was solved again: replaced when the fit passed its check, else kept and said so
    # (the pose solver does not model marker offsets yet, so a measured puppet's fits are often refused)
    text = dialog.advice.text()
    resolved = int(text.split(" key(s) re-solved")[0].rsplit(" ", 1)[1])
    failed = int(text.split(" could not be solved again")[0].rsplit(" ", 1)[1]) if "could not" in text else 0
    assert resolved + failed == 2 and resolved >= 1, text
    assert sum(not (a == b) for a, b in zip(after, before)) == resolved
    for key in after:
        if not any(key == b for b in before):
            assert key.shots.cameras[0].focal_px == pytest.approx(result.cameras[0].focal_px)
    assert window.view3d.project is project and window.view3d.skeleton.puppet is project.puppet
    # the saved project keeps the measured puppet with its offsets
    window.save_as(str(tmp_path / "p.puppetcam"))
    doc_json = json.loads((tmp_path / "p.puppetcam").read_text())
    assert doc_json["puppet"]["version"] == 2 and doc_json["puppet"]["name"] == saved.name

    doc.undo.undo()
    assert project.puppet.name == template.name
    assert np.array_equal(project.puppet.bone_offsets_m, template.bone_offsets_m)
    assert project.timeline.keys == before and project.cameras == () and project.rig_reference is None
    doc.undo.redo()
    assert project.puppet.name == saved.name and project.timeline.keys == after
