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


def test_puppetcam_never_imports_the_app():
    """The app depends on the core, never the reverse: the core's command line finds the app's commands through
    entry points (puppetcam.cli.plugins), so no core module names the app package, not even lazily."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "puppetcam"
    offenders = []
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else []
            offenders += [f"{path.relative_to(root.parent)}: {n}" for n in names if n.split(".")[0] == "app"]
    assert not offenders, offenders


def test_the_apps_view_state_and_the_moved_logic_import_no_qt():
    """The view state the widgets observe is plain Python, and the logic that moved out of the app (the fit check,
    key making, source checks and specs) is core, usable headless."""
    code = (
        "import sys\n"
        "import app.view_state, puppetcam.pipeline.review, puppetcam.pipeline.fit_keys\n"
        "import puppetcam.pipeline.sources, puppetcam.capture.source_checks, puppetcam.events\n"
        "bad = sorted(k for k in sys.modules if k.split('.')[0] in ('PyQt6', 'PyQt5', 'PySide6'))\n"
        "print(bad)\n"
        "sys.exit(1 if bad else 0)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
