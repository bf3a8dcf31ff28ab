"""Export options are bounded (fps, height, the number of frames) and a value a file cannot hold is refused by
name, all before anything is written: the old file stays, no temporary file is left."""

import math

import numpy as np
import pytest

from puppetcam.cli import main
from puppetcam.data import sample_session
from puppetcam.export.bvh import bvh_document, write_bvh
from puppetcam.export.common import MAX_EXPORT_FRAMES, check_fps, check_frames, check_height_m
from puppetcam.export.gltf import write_gltf
from puppetcam.export.tables import frame_table, write_csv, write_json
from puppetcam.project import Project, save_project
from puppetcam.timeline import MAX_HINGE_RAD, Samples, Timeline
from export_helpers import export_timeline

WRITERS = {"bvh": write_bvh, "gltf": write_gltf, "glb": write_gltf, "json": write_json, "csv": write_csv}


def _write(ext, path, timeline, **options):
    if ext in ("gltf", "glb"):
        options.setdefault("sampling", "sampled")
    return WRITERS[ext](path, timeline, **options)


def _short(puppet, rng, end_s=0.2):
    tl = export_timeline(puppet, rng, modes=("smooth", "smooth"))
    return Timeline(puppet, [tl[0], tl[1].replace(time_s=end_s)])


@pytest.fixture
def old_file(tmp_path):
    def make(ext, timeline):
        path = tmp_path / f"anim.{ext}"
        _write(ext, path, timeline, fps=10)
        return path, path.read_bytes()
    return make


def _unchanged(path, before):
    assert path.read_bytes() == before
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name]  # no temporary file left


@pytest.mark.parametrize("ext", list(WRITERS))
@pytest.mark.parametrize("options, problem", [
    ({"fps": 1e7}, "fps must be between 1 and 1000"), ({"fps": 0}, "fps must be between"),
    ({"fps": 0.5}, "fps must be between"), ({"fps": math.nan}, "fps must be between"),
    ({"fps": math.inf}, "fps must be between"), ({"fps": True}, "fps must be a number"),
    ({"fps": "30"}, "fps must be a number"),
    ({"height_m": 1e308}, "height_m must be a character height between 0.001 and 1000 metres"),
    ({"height_m": 0.0}, "height_m must be"), ({"height_m": -1.75}, "height_m must be"),
    ({"height_m": math.inf}, "height_m must be"), ({"height_m": math.nan}, "height_m must be"),
])
def test_an_option_out_of_bounds_is_refused_and_the_old_file_kept(puppet, rng, old_file, ext, options, problem):
    tl = export_timeline(puppet, rng)
    path, before = old_file(ext, tl)
    with pytest.raises(ValueError, match=problem):
        _write(ext, path, tl, **options)
    _unchanged(path, before)


@pytest.mark.parametrize("ext", list(WRITERS))
def test_the_bounds_themselves_are_accepted(tmp_path, puppet, rng, ext):
    tl = _short(puppet, rng, 0.1)
    for fps, height in ((1.0, 1e-3), (1000.0, 1e3)):
        path = tmp_path / f"a{fps:g}.{ext}"
        _write(ext, path, tl, fps=fps, height_m=height)
        assert path.stat().st_size > 0
    assert "nan" not in (tmp_path / f"a1000.{ext}").read_bytes().decode("latin-1").lower()


@pytest.mark.parametrize("ext", list(WRITERS))
def test_an_export_of_too_many_frames_is_refused_before_sampling(puppet, rng, old_file, monkeypatch, ext):
    """A key 10,000 s away at 30 fps: 300,001 frames. The message says how many, about how many bytes, and which
    fps would do; the timeline is never evaluated."""
    tl = _short(puppet, rng)
    path, before = old_file(ext, tl)
    far = Timeline(puppet, [tl[0], tl[1].replace(time_s=1e4)])

    def refuse(*args, **kwargs):
        raise AssertionError("the timeline was sampled")
    monkeypatch.setattr(Timeline, "evaluate", refuse)
    with pytest.raises(ValueError) as info:
        _write(ext, path, far, fps=30)
    text = str(info.value)
    assert "300,001 frames" in text and f"at most {MAX_EXPORT_FRAMES:,} frames" in text
    assert "lower the fps to at most 19," in text and "0 s to 10000 s" in text
    assert " MB of " in text
    _unchanged(path, before)


def test_the_frame_bound_is_exact(puppet, rng):
    edge = _short(puppet, rng, end_s=(MAX_EXPORT_FRAMES - 1) / 1000.0)
    assert check_frames(edge, 1000.0) == MAX_EXPORT_FRAMES
    over = _short(puppet, rng, end_s=MAX_EXPORT_FRAMES / 1000.0)
    with pytest.raises(ValueError, match=f"{MAX_EXPORT_FRAMES + 1:,} frames .*lower the fps to at most 999,"):
        check_frames(over, 1000.0)


def _far_out(puppet, rng, x_m):
    tl = _short(puppet, rng)
    return Timeline(puppet, [tl[0], tl[1].replace(root_t_m=[x_m, 0.0, 0.0])])


@pytest.mark.parametrize("ext, x_m", [("bvh", 1e306), ("json", 1e306), ("csv", 1e306), ("gltf", 1e36),
                                      ("glb", 1e36)])
def test_a_value_the_file_cannot_hold_is_refused_naming_joint_and_time(puppet, rng, old_file, ext, x_m):
    """A key far out, times the largest scale: infinite in float64 (BVH, tables) or in float32 (glTF)."""
    path, before = old_file(ext, _short(puppet, rng))
    with pytest.raises(ValueError) as info:
        _write(ext, path, _far_out(puppet, rng, x_m), height_m=1000.0, fps=30)
    text = str(info.value)
    assert "pelvis" in text and "inf" in text and " s is " in text and "not finite" in text
    _unchanged(path, before)


def test_huge_but_finite_values_never_raise_type_or_overflow_errors(tmp_path, puppet, rng):
    """The largest hinge angle a key holds and a root far out export as finite numbers, with no TypeError from
    the Euler angles nor an OverflowError from formatting."""
    tl = _short(puppet, rng)
    hinge = np.array([MAX_HINGE_RAD if j.dof == "hinge" else 0.0 for j in puppet.joints])
    big = Timeline(puppet, [tl[0].replace(hinge_rad=-hinge), tl[1].replace(hinge_rad=hinge, root_t_m=[1e200, 0, 0])])
    assert write_bvh(tmp_path / "big.bvh", big, fps=30) == 7
    motion = np.array([line.split() for line in (tmp_path / "big.bvh").read_text().split("Frame Time:")[1]
                       .splitlines()[1:]], dtype=float)
    assert motion.shape == (7, 6 + 3 * (len(puppet.joints) - 1)) and np.all(np.isfinite(motion))
    write_csv(tmp_path / "big.csv", big, fps=30)
    write_json(tmp_path / "big.json", big, fps=30)


def test_samples_that_are_not_finite_are_refused_by_name_not_a_type_error(puppet, rng):
    s = _short(puppet, rng).sample(30)
    q = np.array(s.q_wxyz)
    elbow = puppet.index("l_elbow")
    q[3, elbow] = np.nan
    bad = Samples(s.times, q, s.hinge_rad, s.root_q_wxyz, s.root_t_m, s.fps)
    with pytest.raises(ValueError, match=f"BVH: l_elbow .*rotation at {s.times[3]:.6g} s is nan"):
        bvh_document(puppet, bad)
    with pytest.raises(ValueError, match="frame table: .* is nan"):
        frame_table(puppet, bad)


@pytest.mark.parametrize("value, name", [(30, "fps"), (np.float32(24), "--fps")])
def test_the_validators_return_floats_and_name_the_option(value, name):
    assert check_fps(value, name=name) == float(value) and isinstance(check_fps(value), float)
    assert check_height_m(None) is None and check_height_m(np.float64(1.75)) == 1.75
    with pytest.raises(ValueError, match="^--height-m must be"):
        check_height_m(5e3, name="--height-m")


@pytest.fixture
def project_file(tmp_path, puppet, rng):
    path = tmp_path / "p.puppetcam"
    save_project(path, Project.for_puppet(puppet, timeline=export_timeline(puppet, rng)))
    return path


@pytest.mark.parametrize("option, value", [("--fps", "1e7"), ("--fps", "nan"), ("--fps", "0"),
                                           ("--height-m", "1e308"), ("--height-m", "-1")])
def test_cli_export_refuses_an_option_out_of_bounds_in_one_line(tmp_path, project_file, capsys, option, value):
    out = tmp_path / "anim.bvh"
    assert main(["export", str(project_file), "--bvh", str(out), option, value]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{option} must be" in err and f"got {float(value)!r}" in err
    assert not out.exists()


def test_cli_export_of_too_many_frames_says_what_to_change(tmp_path, puppet, rng, capsys):
    tl = _short(puppet, rng)
    path = tmp_path / "far.puppetcam"
    save_project(path, Project.for_puppet(puppet, timeline=Timeline(puppet, [tl[0], tl[1].replace(time_s=9e5)])))
    out = tmp_path / "anim.json"
    assert main(["export", str(path), "--json", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "27,000,001 frames" in err and "GB of JSON" in err
    assert not out.exists()


@pytest.mark.parametrize("option, value", [("--fps", "1e7"), ("--height-m", "1e308"), ("--fps", "inf")])
def test_cli_replay_refuses_an_option_out_of_bounds_before_any_work(tmp_path, capsys, option, value):
    out = tmp_path / "replay"
    assert main(["replay", str(sample_session("keyframes")), "--out", str(out), "--quiet", option, value]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{option} must be" in err
    assert not out.exists()
