"""An export path that cannot be written gives a clear error, and nothing is lost."""

import pytest

from puppetcam.cli import main
from puppetcam.export.bvh import write_bvh
from puppetcam.export.gltf import write_gltf
from puppetcam.export.tables import write_csv, write_json
from puppetcam.project import Project, save_project
from puppetcam.timeline import Timeline
from export_helpers import export_timeline

WRITERS = {"bvh": write_bvh, "gltf": write_gltf, "glb": write_gltf, "json": write_json, "csv": write_csv}


@pytest.mark.parametrize("ext", list(WRITERS))
def test_missing_folder_is_a_clear_error(tmp_path, puppet, rng, ext):
    tl = export_timeline(puppet, rng)
    target = tmp_path / "no" / "such" / f"out.{ext}"
    with pytest.raises(OSError, match="does not exist") as info:
        WRITERS[ext](target, tl)
    assert str(target) in str(info.value)


@pytest.mark.parametrize("ext", list(WRITERS))
def test_a_failed_write_keeps_the_previous_file(tmp_path, puppet, rng, monkeypatch, ext):
    tl = export_timeline(puppet, rng)
    target = tmp_path / f"out.{ext}"
    WRITERS[ext](target, tl, fps=10)
    before = target.read_bytes()
    import puppetcam.fileio as fileio

    def crash(*args):
        raise OSError("simulated crash before the rename")
    monkeypatch.setattr(fileio.os, "replace", crash)
    with pytest.raises(OSError, match="simulated"):
        WRITERS[ext](target, tl, fps=60)
    monkeypatch.undo()
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == [target.name]


def test_a_target_that_is_a_folder(tmp_path, puppet, rng):
    (tmp_path / "taken.bvh").mkdir()
    with pytest.raises(OSError):
        write_bvh(tmp_path / "taken.bvh", export_timeline(puppet, rng))
    assert (tmp_path / "taken.bvh").is_dir()


def test_an_empty_timeline_has_nothing_to_export(tmp_path, puppet):
    with pytest.raises(ValueError, match="no keys"):
        write_bvh(tmp_path / "x.bvh", Timeline(puppet))


def test_cli_export_writes_every_format(tmp_path, puppet, rng, capsys):
    project = Project.for_puppet(puppet, timeline=export_timeline(puppet, rng))
    path = tmp_path / "p.puppetcam"
    save_project(path, project)
    saved = path.read_bytes()
    outs = {k: tmp_path / f"anim.{k}" for k in ("bvh", "glb", "json", "csv")}
    assert main(["export", str(path), "--bvh", str(outs["bvh"]), "--gltf", str(outs["glb"]), "--json",
                 str(outs["json"]), "--csv", str(outs["csv"]), "--fps", "25", "--height-m", "1.8"]) == 0
    out = capsys.readouterr().out
    assert all(p.is_file() and str(p) in out for p in outs.values())
    assert "51 frames at 25 fps" in out
    # an unwritable output: one line naming it, exit 2, the project untouched
    bad = tmp_path / "missing" / "anim.bvh"
    assert main(["export", str(path), "--bvh", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(bad) in err
    assert path.read_bytes() == saved
    assert main(["export", str(path)]) == 2
    assert "nothing to export" in capsys.readouterr().err
    assert main(["export", str(tmp_path / "nope.puppetcam"), "--csv", str(tmp_path / "x.csv")]) == 2
    assert "no such project file" in capsys.readouterr().err
