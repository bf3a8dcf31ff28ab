"""The scripting surface: the top-level names and puppetcam.export's, imported on first use."""

import ast
import inspect
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import puppetcam
import puppetcam.export

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = [puppetcam, puppetcam.export]


def _fresh(code):
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout


@pytest.mark.parametrize("package", PACKAGES, ids=lambda p: p.__name__)
def test_every_public_name_resolves_in_a_fresh_interpreter(package):
    names = _fresh(f"import {package.__name__} as p\n"
                   "for n in p.__all__: assert getattr(p, n) is not None, n\n"
                   "print(' '.join(p.__all__))\n").split()
    assert names == sorted(package.__all__) and names
    assert set(package.__all__) <= set(dir(package))


@pytest.mark.parametrize("package", ["puppetcam", "puppetcam.export"])
def test_importing_the_package_imports_no_heavy_library(package):
    """The names are imported when used: `import puppetcam` (and the CLI's start) costs no OpenCV or numba."""
    heavy = _fresh(f"import sys, {package}\n"
                   "print(' '.join(m for m in ('numpy', 'cv2', 'scipy', 'numba') if m in sys.modules))\n")
    assert heavy.split() == []


@pytest.mark.parametrize("package", PACKAGES, ids=lambda p: p.__name__)
def test_the_type_stub_lists_the_same_names(package):
    stub = Path(package.__file__).with_suffix(".pyi")
    names = set()
    for node in ast.parse(stub.read_text()).body:
        if isinstance(node, ast.ImportFrom):
            names |= {a.asname for a in node.names if a.asname == a.name}
        elif isinstance(node, ast.ClassDef):
            names.add(node.name)
    assert names == set(package.__all__)


def test_the_stubs_and_the_typed_marker_ship_with_the_package():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert {"py.typed", "__init__.pyi"} <= set(data["puppetcam"]) and "__init__.pyi" in data["puppetcam.export"]
    assert (ROOT / "puppetcam" / "py.typed").is_file()


def test_help_lists_every_entry_point_with_one_line():
    listed = {m.group(1) for m in re.finditer(r"^(\w+)\s{2,}\S", puppetcam.__doc__, re.M)}
    assert listed == set(puppetcam.__all__)


def test_the_solve_package_calls_the_solve_function(puppet):
    from puppetcam.solve.solver import solve

    assert callable(puppetcam.solve) and puppetcam.solve.solve is solve
    assert inspect.signature(puppetcam.solve) == inspect.signature(solve)
    with pytest.raises(ValueError):
        puppetcam.solve(puppet, [[[1.0, 2.0]]], [])  # the call reaches the function's own checks


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="write_fbx"):
        puppetcam.export.write_fbx  # noqa: B018
