"""``puppetcam calibrate puppet`` and ``puppetcam bench selfcal``: files written whole or not at all."""

import json

import numpy as np
import pytest

from puppetcam import FileFormatError
from puppetcam.calibration import load_intrinsics, load_rig
from puppetcam.cli import main
from puppetcam.cli.selfcal import parse_length
from puppetcam.model import default_puppet, load_puppet
from puppetcam.selfcal.points_file import load_points, save_points
from puppetcam.synth.selfcal import selfcal_session

BASE = default_puppet()


@pytest.fixture(scope="module")
def session():
    return selfcal_session(BASE, np.random.default_rng(41), frame_sets=12, cameras=2)


def test_points_file_round_trip(tmp_path, session):
    path = tmp_path / "points.json"
    save_points(path, BASE, session.points, session.cameras, ["cam0", "cam1"])
    sets, covs, cams, ids = load_points(path, BASE)
    assert ids == ("cam0", "cam1") and len(sets) == 12 and covs == [None] * 12
    assert np.array_equal(np.isnan(sets[3]), np.isnan(session.points[3]))
    assert np.allclose(np.nan_to_num(sets[3]), np.nan_to_num(session.points[3]))
    assert not cams[0].calibrated and (cams[0].width, cams[0].height) == (640, 480)


def test_points_file_keeps_the_rim_coverage_and_reads_version_1(tmp_path, session):
    rng = np.random.default_rng(3)
    given = [rng.uniform(0.3, 1.0, p.shape[:3]) for p in session.points]
    given[1] = None  # a frame-set whose coverage is not known
    path = tmp_path / "points.json"
    save_points(path, BASE, session.points, session.cameras, ["cam0", "cam1"], coverage=given)
    sets, covs, _, _ = load_points(path, BASE)
    assert covs[1].shape == sets[1].shape[:3] and np.isnan(covs[1]).all()
    seen = np.isfinite(sets[0][..., 0])
    np.testing.assert_allclose(covs[0][seen], given[0][seen])
    assert np.isnan(covs[0][~seen]).all()
    # a version-1 file (no coverage) still reads
    doc = json.loads(path.read_text())
    del doc["coverage"]
    doc["version"] = 1
    old = tmp_path / "v1.json"
    old.write_text(json.dumps(doc))
    sets1, covs1, _, _ = load_points(old, BASE)
    assert covs1 == [None] * len(sets) and all(np.array_equal(a, b, equal_nan=True) for a, b in zip(sets, sets1))


@pytest.mark.parametrize("change, words", [
    (lambda d: d["coverage"][2][0][1].__setitem__(4, 1.5), "coverage[2][0][1][4]"),
    (lambda d: d["coverage"][2][0][1].__setitem__(4, 0), "coverage[2]: a seen marker's rim coverage must be above 0"),
    (lambda d: d["coverage"].pop(), "coverage"),
    (lambda d: d["coverage"][0].pop(), "coverage[0]"),
])
def test_points_file_names_bad_coverage(tmp_path, session, change, words):
    path = tmp_path / "points.json"
    save_points(path, BASE, session.points, session.cameras, ["cam0", "cam1"],
                coverage=[np.full(p.shape[:3], 0.9) for p in session.points])
    doc = json.loads(path.read_text())
    change(doc)
    path.write_text(json.dumps(doc))
    with pytest.raises(FileFormatError) as err:
        load_points(path, BASE)
    assert words in str(err.value) and "points.json" in str(err.value)


def test_calibrate_puppet_writes_loadable_files(tmp_path, session, capsys):
    pts = tmp_path / "points.json"
    save_points(pts, BASE, session.points, session.cameras, ["cam0", "cam1"])
    out = tmp_path / "measured"
    knee = float(np.linalg.norm(session.truth.joints[BASE.index("l_knee")].offset_m))
    assert main(["calibrate", "puppet", str(pts), "--out", str(out), "--bone", f"l_knee={knee * 1000:.3f}mm",
                 "--quiet"]) == 0
    assert "wrote" in capsys.readouterr().out
    puppet = load_puppet(out / "puppet.toml")
    assert abs(np.linalg.norm(puppet.joints[BASE.index("l_knee")].offset_m) - knee) < 1e-6
    assert np.any(puppet.marker_offsets_m != 0)
    for c, cid in enumerate(["cam0", "cam1"]):
        f = load_intrinsics(out / f"{cid}.yaml").focal_px
        assert abs(f / session.cameras[c].focal_px - 1) < 0.03
    rig = load_rig(out / "rig.json")
    assert rig.camera_ids == ("cam0", "cam1")
    assert "+-" in (out / "selfcal.txt").read_text()
    assert sorted(p.name for p in out.iterdir()) == ["cam0.yaml", "cam1.yaml", "puppet.toml", "rig.json",
                                                     "selfcal.txt"]


def test_a_failed_run_leaves_the_previous_files(tmp_path, session, capsys):
    out = tmp_path / "measured"
    out.mkdir()
    before = {"puppet.toml": "old puppet\n", "cam0.yaml": "old cam0\n", "rig.json": "old rig\n"}
    for name, text in before.items():
        (out / name).write_text(text)
    few = tmp_path / "few.json"
    save_points(few, BASE, session.points[:3], session.cameras, ["cam0", "cam1"])
    assert main(["calibrate", "puppet", str(few), "--out", str(out), "--quiet"]) == 2
    assert "too few poses" in capsys.readouterr().err
    pts = tmp_path / "points.json"
    save_points(pts, BASE, session.points, session.cameras, ["cam0", "cam1"])
    for bad, words in ((["--bone", "l_tail=5cm"], "no joint 'l_tail'"), (["--bone", "l_elbow=-5cm"], "not a length"),
                       (["--bone", "l_elbow=5"], "with a unit"), (["--height-cm", "3000"], "between 1 cm and 10 m"), (["--height-cm", "200"], "plausible height")):
        assert main(["calibrate", "puppet", str(pts), "--out", str(out), "--quiet"] + bad) == 2
        assert words in capsys.readouterr().err
    assert {p.name: p.read_text() for p in out.iterdir()} == before


def test_parse_length():
    assert parse_length("5.6cm", "x") == pytest.approx(0.056)
    assert parse_length("56 mm", "x") == pytest.approx(0.056)
    assert parse_length("0.056m", "x") == pytest.approx(0.056)
    with pytest.raises(ValueError, match="with a unit"):
        parse_length("5.6", "--bone l_elbow")


def test_bench_selfcal_writes_the_report(tmp_path, capsys):
    from puppetcam.bench import selfcal as bench

    report = bench.run(BASE, bench.SelfcalBenchConfig(puppets=1, seed=5, replay=False), rows=((2, 1, 10),))
    row = report["rows"][0]
    for key in ("bone_median_pct", "bone_max_pct", "marker_median_mm", "focal_max_pct", "rig_max_deg",
                "seconds_max"):
        assert np.isfinite(row[key])
    # the errors over the reported standard deviations: about 1 when the uncertainties are honest (0.93 measured);
    # a std off by a factor of 2 either way (the noise variance left out, say) falls outside
    assert 0.5 < row["z_rms"] < 2.0 and row["z_beyond_3_pct"] < 5
    assert "sets" in bench.format_table(report)
    json.dumps(report)


def test_recording_gives_held_frame_sets():
    import puppetcam
    from puppetcam.selfcal.sources import from_recording

    sets, coverage, cams, ids = from_recording(puppetcam.data.sample_session("keyframes"), BASE)
    assert ids == ("cam0", "cam1") and len(sets) >= 3 and len(coverage) == len(sets)
    assert all(s.shape == (1, 2, len(BASE.marker_joints), 2) for s in sets)
    # each held pose brings its detections' rim coverage: known where its marker is, a share of the rim
    for s, cov in zip(sets, coverage):
        seen = np.isfinite(s[..., 0])
        assert cov.shape == s.shape[:3] and np.isnan(cov[~seen]).all()
        assert np.all((cov[seen] > 0) & (cov[seen] <= 1))


def test_shot_folder_gives_its_poses_with_their_coverage():
    import puppetcam
    from puppetcam.selfcal.sources import from_shot_folder

    sets, coverage, cams, ids = from_shot_folder(puppetcam.data.sample_session("shots"), BASE)
    assert ids == ("cam0",) and len(sets) == 3 and [len(s) for s in sets] == [3, 2, 3]
    for s, cov in zip(sets, coverage):
        seen = np.isfinite(s[..., 0])
        assert cov.shape == s.shape[:3] and np.isnan(cov[~seen]).all()
        assert np.all((cov[seen] > 0) & (cov[seen] <= 1))
    assert np.nanmin(np.concatenate([c.ravel() for c in coverage])) < 0.9  # partly covered markers are told apart
