"""The core library never imports Qt; the GUI depends on it, never the reverse."""

import subprocess
import sys


def test_puppetcam_imports_without_qt():
    code = (
        "import importlib, pkgutil, sys, puppetcam\n"
        "for m in pkgutil.walk_packages(puppetcam.__path__, 'puppetcam.'):\n"
        "    if not m.name.endswith('__main__'): importlib.import_module(m.name)\n"
        "bad = sorted(k for k in sys.modules if k.split('.')[0] in ('PyQt6', 'PyQt5', 'PySide6'))\n"
        "print(bad)\n"
        "sys.exit(1 if bad else 0)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
