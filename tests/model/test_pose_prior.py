"""The pose prior learned from real motion: its file, its scores, its fit to a puppet, and its rebuild."""

import json
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from puppetcam import FileFormatError
from puppetcam.model import gmm
from puppetcam.model.pose_prior import (BUNDLED_PATH, FORMAT, VERSION, PosePrior, fit_pose_prior, load_pose_prior,
                                        pose_prior_for, save_pose_prior)
from puppetcam.model.puppet import puppet_from_dict
from puppetcam.synth import prior_clips
from puppetcam.synth.deepmimic import bundled_deepmimic_clips
from puppetcam.synth.problems import random_pose

SHARED = Path(__file__).resolve().parents[3] / "shared" / "motion"
needs_shared = pytest.mark.skipif(not (SHARED / "deepmimic").is_dir() or not (SHARED / "cmu_02_01_walk.bvh").is_file(),
                                  reason=f"the training clips are not on this machine (looked in {SHARED})")


@pytest.fixture(scope="module")
def prior():
    return load_pose_prior()


@pytest.fixture(scope="module")
def held_out_poses(puppet):
    return prior_clips.poses_of(prior_clips.held_out_motions(puppet))


def test_the_bundled_prior_loads_and_says_what_it_was_fitted_on(prior, puppet):
    doc = json.loads(BUNDLED_PATH.read_text())
    assert doc["format"] == FORMAT and doc["version"] == VERSION
    assert BUNDLED_PATH.stat().st_size < 100_000
    assert [m.names for m in prior.limbs] == [("l_shoulder", "l_elbow", "l_wrist"), ("r_shoulder", "r_elbow", "r_wrist"),
                                              ("l_hip", "l_knee", "l_ankle"), ("r_hip", "r_knee", "r_ankle")]
    assert prior.ranking_weight_px > 0
    assert set(prior.held_out_clips) == set(prior_clips.HELD_OUT)
    assert not set(prior.held_out_clips) & set(prior.training_clips)
    # the held-out clips are the bundled ones: the measurement needs no ../shared
    assert set(prior.held_out_clips) <= {p.stem for p in bundled_deepmimic_clips()}
    assert any("mocap.cs.cmu.edu" in c for c in prior.credits) and any("DeepMimic" in c for c in prior.credits)
    assert prior.matches(puppet)
    data = tomllib.loads((Path(__file__).resolve().parents[2] / "pyproject.toml").read_text())
    assert "data/pose_prior.json" in data["tool"]["setuptools"]["package-data"]["puppetcam.model"]


def _bundled_doc():
    return json.loads(BUNDLED_PATH.read_text())


def test_a_newer_version_is_refused_by_name(tmp_path):
    doc = _bundled_doc()
    doc["version"] = VERSION + 1
    path = tmp_path / "prior.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(FileFormatError, match=r"prior\.json.*version.*newer puppetcam"):
        load_pose_prior(path)


def _set(path_keys, value):
    def edit(doc):
        target = doc
        for k in path_keys[:-1]:
            target = target[k]
        target[path_keys[-1]] = value(target[path_keys[-1]]) if callable(value) else value
    return edit


@pytest.mark.parametrize("edit, field", [
    (_set(["format"], "puppetcam.puppet"), "format"),
    (_set(["ranking_weight_px"], -1.0), "ranking_weight_px"),
    (_set(["ranking_weight_px"], "0.5"), "ranking_weight_px"),
    (lambda d: d.pop("limbs"), "limbs"),
    (_set(["limbs", 0, "weights"], lambda w: [v * 2 for v in w]), r"limbs\[0\]\.weights"),
    (_set(["limbs", 1, "means"], lambda m: m[:-1]), r"limbs\[1\]\.means"),
    (_set(["limbs", 2, "covariances", 0, 0, 0], -1.0), r"limbs\[2\]\.covariances\[0\]"),
    (_set(["limbs", 3, "covariances", 1, 0, 1], 5.0), r"limbs\[3\]\.covariances\[1\]"),
    (_set(["limbs", 0, "ball"], ""), r"limbs\[0\]\.ball"),
    (_set(["limbs", 0, "colour"], "red"), r"limbs\[0\]\.colour"),
    (_set(["feature"], "euler angles"), "feature"),
])
def test_a_malformed_prior_names_the_file_and_field(tmp_path, edit, field):
    doc = _bundled_doc()
    edit(doc)
    path = tmp_path / "bad_prior.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(FileFormatError, match=rf"bad_prior\.json.*{field}"):
        load_pose_prior(path)


def test_not_json_is_refused_by_name(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{"format": "puppetcam.pose_prior", ')
    with pytest.raises(FileFormatError, match="broken.json"):
        load_pose_prior(path)


def test_save_and_load_round_trip(tmp_path, prior, puppet, held_out_poses):
    path = tmp_path / "again.json"
    save_pose_prior(path, prior)
    again = load_pose_prior(path)
    R = np.stack([p.R_local for p in held_out_poses[::10]])
    np.testing.assert_allclose(again.nll(puppet, R), prior.nll(puppet, R), rtol=1e-6, atol=1e-6)
    assert again.ranking_weight_px == prior.ranking_weight_px and again.training_clips == prior.training_clips


def test_real_poses_score_higher_than_uniform_random_ones(prior, puppet, held_out_poses):
    rng = np.random.default_rng(4)
    uniform = prior.nll(puppet, np.stack([random_pose(puppet, rng).R_local for _ in range(200)]))
    real = prior.nll(puppet, np.stack([p.R_local for p in held_out_poses]))
    assert np.median(real) < np.median(uniform) - 10.0
    # a random real pose beats a random uniform one nine times in ten
    assert (real[:, None] < uniform[None, :]).mean() > 0.9


def test_the_prior_is_mirror_symmetric(prior, puppet, held_out_poses):
    """Trained on every pose and its mirror image: a left kick is as likely as a right one."""
    from puppetcam.model.pose_prior import mirrored

    F = prior.features(puppet, np.stack([p.R_local for p in held_out_poses[::5]]))
    G = mirrored(F, prior.limb_names)
    a = np.stack([m.nll(F[:, k]) for k, m in enumerate(prior.limbs)], axis=1).sum(axis=1)
    b = np.stack([m.nll(G[:, k]) for k, m in enumerate(prior.limbs)], axis=1).sum(axis=1)
    assert np.median(np.abs(a - b)) < 0.25 * np.median(np.abs(a)) + 1.0


def _puppet_without(puppet_doc, name):
    doc = dict(puppet_doc)
    doc["joints"] = [j for j in doc["joints"] if j["name"] != name and j.get("parent") != name]
    return puppet_from_dict(doc, source="cut.toml")


def test_a_puppet_without_the_limbs_gets_no_prior_or_a_clear_error(prior):
    from puppetcam.model import default_puppet_path
    from puppetcam.solve import SolverOptions, solve
    from puppetcam.synth.problems import make_problem

    doc = tomllib.loads(default_puppet_path().read_text())
    cut = _puppet_without(doc, "l_elbow")
    assert pose_prior_for(cut) is None  # the default: rank without it
    with pytest.raises(ValueError, match="l_elbow"):
        pose_prior_for(cut, prior)  # asked for by name: say why not
    pr = make_problem(cut, np.random.default_rng(0), n_cameras=1)
    assert solve(cut, pr.points_px, pr.cameras)  # the one-camera solve still ranks, by the limits
    with pytest.raises(ValueError, match="l_elbow"):
        solve(cut, pr.points_px, pr.cameras, options=SolverOptions(pose_prior=prior))


def test_solver_options_refuse_a_wrong_prior():
    from puppetcam.solve import SolverOptions

    with pytest.raises(ValueError, match="pose_prior"):
        SolverOptions(pose_prior="bundled")


def test_em_recovers_two_separated_clusters():
    rng = np.random.default_rng(0)
    X = np.concatenate([rng.normal([0, 0], 0.1, (300, 2)), rng.normal([3, 1], 0.2, (100, 2))])
    w, mu, cov, ll, _ = gmm.fit_gmm(X, 2, np.random.default_rng(1), reg=1e-6)
    order = np.argsort(mu[:, 0])
    np.testing.assert_allclose(w[order], [0.75, 0.25], atol=0.02)
    np.testing.assert_allclose(mu[order], [[0, 0], [3, 1]], atol=0.05)
    np.testing.assert_allclose(np.sqrt(np.diagonal(cov[order], axis1=1, axis2=2)), [[0.1, 0.1], [0.2, 0.2]], rtol=0.2)
    assert np.isclose(ll, gmm.log_density(X, w, mu, cov).mean())


@needs_shared
def test_rebuilding_from_the_clips_gives_the_bundled_mixtures(prior, puppet):
    """The script's fit (same clips, settings and seed) reproduces the shipped file's mixtures."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("build_pose_prior", Path(__file__).resolve().parents[2] / "scripts"
                                                  / "build_pose_prior.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    R = prior_clips.stacked_rotations(prior_clips.training_motions(puppet))
    again = fit_pose_prior(puppet, R, np.random.default_rng(script.SEED), components=script.COMPONENTS, reg=script.REG)
    for a, b in zip(again.limbs, prior.limbs):
        np.testing.assert_allclose(a.weights, b.weights, atol=1e-5)
        np.testing.assert_allclose(a.means, b.means, atol=1e-5)
        np.testing.assert_allclose(a.covariances, b.covariances, atol=1e-5)
    assert prior.training_clips == prior_clips.TRAINING


def test_a_limb_without_a_bone_gets_no_prior(prior):
    from puppetcam.model import default_puppet_path

    doc = tomllib.loads(default_puppet_path().read_text())
    for j in doc["joints"]:
        if j["name"] == "r_ankle":
            j["offset_m"] = [0.0, 0.0, 0.0]
    flat = puppet_from_dict(doc, source="flat.toml")
    assert pose_prior_for(flat) is None
    with pytest.raises(ValueError, match="r_knee.*r_ankle.*same point"):
        prior.check_puppet(flat)
