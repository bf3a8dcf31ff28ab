"""The Examples of the public entry points (numpydoc sections) and the scripts of docs/scripting.md run as
doctests on the bundled samples, each in its own temporary folder (they write files where they stand)."""

import doctest
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE

MODULES = [
    "puppetcam.data",
    "puppetcam.pipeline.replay",
    "puppetcam.solve.solver",
    "puppetcam.solve.flips",
    "puppetcam.shots.solve",
    "puppetcam.shots.advice",
    "puppetcam.markers.detector",
    "puppetcam.markers.profile",
    "puppetcam.timeline.document",
    "puppetcam.export.bvh",
    "puppetcam.export.gltf",
    "puppetcam.export.gltf_mesh",
    "puppetcam.export.names",
    "puppetcam.export.tables",
    "puppetcam.project.document",
    "puppetcam.project.fileformat",
    "puppetcam.model.puppet",
    "puppetcam.model.puppet_writer",
    "puppetcam.synth.proportions",
    "puppetcam.model.camera",
    "puppetcam.model.pose_prior",
    "puppetcam.calibration.yaml_io",
]
PAGES = ["docs/scripting.md", "docs/replay.md"]


def _examples(module):
    return [t for t in doctest.DocTestFinder().find(module) if t.examples]


@pytest.mark.parametrize("name", MODULES)
def test_the_examples_of_the_module_run(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    module = importlib.import_module(name)
    tests = _examples(module)
    assert tests, f"{name} has no examples"
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    for test in tests:
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed (output above)"


@pytest.mark.parametrize("page", PAGES)
def test_the_scripts_of_the_page_run(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = doctest.testfile(str(ROOT / page), module_relative=False, optionflags=FLAGS, report=True)
    assert result.attempted > 0 and result.failed == 0, f"{result.failed} of {result.attempted} failed in {page}"
