"""Drawing with Blender without bpy, or with a Blender that fails, says what to do (no bpy needed here)."""

import sys

import pytest

from puppetcam.synth import blender_session

IMAGE = {"path": "/nonexistent/never.png", "width": 64, "height": 48, "f_px": 60.0, "cx": 32.0, "cy": 24.0,
         "spheres": [], "capsules": []}


def test_no_python_with_bpy_names_what_to_install(monkeypatch):
    monkeypatch.setattr("puppetcam.stream.addon.bpy_python", lambda: None)
    with pytest.raises(RuntimeError, match=r"needs a Python with bpy.*\.venv-blender.*PUPPETCAM_BPY_PYTHON"):
        blender_session.render([IMAGE])


def test_a_blender_that_fails_is_reported_with_what_it_said():
    # this Python has no bpy: the script fails at its import, and nothing is written
    with pytest.raises(RuntimeError, match=r"(?s)failed drawing the images \(exit 1; 1 not written\).*"
                       r"No module named .bpy."):
        blender_session.render([IMAGE], python=sys.executable)
