"""The screenshot script runs in a real X session (Xvfb) and writes the pictures the docs show."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="xvfb-run is not installed (Debian package xvfb)")
def test_screenshot_script_under_xvfb(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "QT_QPA_PLATFORM"}  # a real X server this time
    out = subprocess.run(["xvfb-run", "-a", sys.executable, str(ROOT / "scripts" / "screenshots.py"),
                          "--out", str(tmp_path)], capture_output=True, text=True, timeout=300, env=env)
    assert out.returncode == 0, out.stdout + out.stderr
    for name in ("main_window.png", "main_window_zoomed.png", "measure_puppet.png"):
        img = cv2.imread(str(tmp_path / name))
        assert img is not None and img.shape[0] >= 600 and img.shape[1] >= 900
        assert img.std() > 10  # a real window with content, not a blank screen
