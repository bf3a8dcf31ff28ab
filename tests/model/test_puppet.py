import re
from pathlib import Path

import pytest

from puppetcam import FileFormatError
from puppetcam.model import load_puppet

MANNEQUIN = Path(__file__).resolve().parents[2] / "calib" / "puppets" / "mannequin.toml"


def test_default_mannequin_is_the_papers_figure(puppet):
    assert puppet.n_internal == 16
    assert len(puppet.marker_names) == 15
    assert {j.dof for j in puppet.joints} == {"fixed", "ball", "hinge"}
    assert sum(j.dof == "ball" for j in puppet.joints) == 4
    assert sum(j.dof == "hinge" for j in puppet.joints) == 4
    rigid = {puppet.marker_names[m] for m in puppet.rigid_root_markers()}
    assert rigid == {"pelvis", "chest", "head", "l_shoulder", "r_shoulder", "l_hip", "r_hip"}
    assert 0.25 < puppet.height_m < 0.35


def _write(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


GOOD = MANNEQUIN.read_text()

BAD = {
    "format": (GOOD.replace('format = "puppetcam.puppet"', 'format = "something"'), "format"),
    "newer version": (GOOD.replace("version = 1", "version = 7"), "newer puppetcam"),
    "dof": (GOOD.replace('dof = "hinge"', 'dof = "slider"', 1), "dof"),
    "parent": (GOOD.replace('parent = "l_shoulder"', 'parent = "nobody"'), "parent"),
    "duplicate": (GOOD.replace('name = "r_wrist"', 'name = "l_wrist"'), "duplicate"),
    "axis": (GOOD.replace("axis = [-1.0, 0.0, 0.0]", "axis = [0.0, 0.0, 0.0]", 1), "axis"),
    "limits": (GOOD.replace("limits_deg = [0.0, 150.0]", "limits_deg = [150.0, 0.0]", 1), "limits_deg"),
    "offset": (GOOD.replace("offset_m = [0.0, -0.056, 0.0]", 'offset_m = [0.0, "x", 0.0]', 1), "offset_m"),
    "unknown field": (GOOD.replace('name = "pelvis"', 'name = "pelvis"\ncolour = "red"'), "unknown field"),
    "not toml": ("joints = [[[", "not valid TOML"),
    "height": (GOOD.replace("height_m = 0.30", "height_m = -1"), "height_m"),
    "colour": (re.sub(r'colour_hex = "#[0-9a-fA-F]{6}"', 'colour_hex = "red"', GOOD, count=1), "colour_hex"),
    # issue 11: these loaded, or escaped as another exception
    "infinite height": (GOOD.replace("height_m = 0.30", "height_m = inf"), "height_m: must be a finite number"),
    "huge height": (GOOD.replace("height_m = 0.30", "height_m = 1" + "0" * 400), "height_m: must be a number in"),
    "height in text": (GOOD.replace("height_m = 0.30", 'height_m = "0.30"'), "height_m: must be a number"),
    "infinite sigma": (GOOD.replace("sigma_deg = 60.0", "sigma_deg = inf", 1), "sigma_deg: must be a finite number"),
    "nan limit": (GOOD.replace("limits_deg = [0.0, 150.0]", "limits_deg = [nan, 150.0]", 1), "limits_deg[0]"),
    "nan axis": (GOOD.replace("axis = [-1.0, 0.0, 0.0]", "axis = [nan, 0.0, 0.0]", 1), "axis[0]"),
    "infinite offset": (GOOD.replace("offset_m = [0.0, -0.056, 0.0]", "offset_m = [0.0, -inf, 0.0]", 1),
                        "offset_m[1]"),
    "parent as a list": (GOOD.replace('parent = "l_shoulder"', 'parent = ["l_shoulder"]'),
                         "parent: must be a string naming a joint listed before it, got a list"),
    "marker as a number": (GOOD.replace("marker = true", "marker = 1", 1), "marker: must be true or false"),
    "colour as a list": (re.sub(r'colour_hex = "#[0-9a-fA-F]{6}"', 'colour_hex = ["#ff0000"]', GOOD, count=1),
                         "colour_hex: must be a string"),
    "euler as a number": (GOOD.replace('euler = "ZXY"', "euler = 7", 1), "euler: must be a string"),
    "joints not tables": ('format = "puppetcam.puppet"\nversion = 1\nheight_m = 0.3\njoints = [1, 2]\n',
                          "joints[0]: must be an object"),
    "a table for a name": (GOOD.replace('name = "pelvis"', "name = {first = 1}"), "name: must be a string"),
    "version as text": (GOOD.replace("version = 1", 'version = "1"'), "version: unsupported version '1'"),
    "deep nesting": (GOOD.replace("offset_m = [0.0, -0.056, 0.0]", "offset_m = " + "[" * 100 + "]" * 100, 1),
                     "nested more than 64 deep"),
    "syntax error": (GOOD.replace('dof = "hinge"', "dof = hinge", 1), "line 66: not valid TOML: Invalid value (column 7)"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_puppet_file_names_file_and_field(case, tmp_path):
    text, expected = BAD[case]
    path = _write(tmp_path, text)
    with pytest.raises(FileFormatError) as info:
        load_puppet(path)
    message = str(info.value)
    assert str(path) in message
    assert expected in message


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(FileFormatError, match="no such puppet file"):
        load_puppet(tmp_path / "absent.toml")


def test_bytes_that_are_not_utf8_name_the_file_and_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_bytes(GOOD.replace('name = "pelvis"', 'name = "p\xe9lvis"').encode("latin-1"))
    with pytest.raises(FileFormatError, match=r"bad.toml: line \d+: not UTF-8 text") as info:
        load_puppet(path)
    assert "\n" not in str(info.value)


def test_a_puppet_file_too_big_is_refused(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text(GOOD + "#" * 2**20)
    with pytest.raises(FileFormatError, match="more than the 1 MiB a puppet file may be"):
        load_puppet(path)
