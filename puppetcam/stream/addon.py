"""The Blender add-on as an installable zip (``puppetcam blender-addon --out FILE.zip``).

The add-on's source is ``integrations/blender/puppetcam_live`` of the checkout (or of the installed share); the
zip adds :mod:`puppetcam.stream.client` as ``stream_client.py``, so the add-on and puppetcam speak the same
protocol from one source file.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
import zipfile
from pathlib import Path

from ..fileio import atomic_write_bytes

ADDON = "puppetcam_live"
LAYOUTS = ("extension", "legacy")


def addon_source() -> Path:
    """The add-on's folder: the checkout's ``integrations/blender/puppetcam_live`` or the installed share's."""
    here = Path(__file__).resolve()
    for base in (here.parents[2], Path(sys.prefix) / "share" / "puppetcam"):
        candidate = base / "integrations" / "blender" / ADDON
        if (candidate / "__init__.py").is_file():
            return candidate
    raise FileNotFoundError(f"the Blender add-on integrations/blender/{ADDON} is not installed with puppetcam")


BPY_PYTHON_ENV = "PUPPETCAM_BPY_PYTHON"


@functools.lru_cache(maxsize=1)
def bpy_python():
    """A Python that imports ``bpy`` (Blender as a module), to run Blender's side of the tests and the stream
    bench in: $PUPPETCAM_BPY_PYTHON (the only one tried when given), else the checkout's ``.venv-blender`` (bpy
    needs numpy < 2, which the OpenCV puppetcam uses does not allow, so it lives in a virtualenv of its own:
    ``python3 -m venv .venv-blender && .venv-blender/bin/pip install -e ".[blender]"``), else this Python. Each
    candidate is asked whether it finds bpy. None when none does."""
    given = os.environ.get(BPY_PYTHON_ENV)
    root = Path(__file__).resolve().parents[2]
    candidates = [given] if given else [root / ".venv-blender" / "bin" / "python",
                                        root / ".venv-blender" / "Scripts" / "python.exe", sys.executable]
    for python in candidates:
        if python and Path(python).is_file() and _finds_bpy(python):
            return str(python)
    return None


def _finds_bpy(python):
    try:
        run = subprocess.run([str(python), "-c", "import importlib.util, sys; "
                              "sys.exit(importlib.util.find_spec('bpy') is None)"], capture_output=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return run.returncode == 0


def addon_files():
    """{path in the add-on: bytes}: its sources, presets and manifest, and the vendored stream client."""
    src = addon_source()
    files = {}
    for path in sorted(src.rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts and path.suffix in (".py", ".json", ".toml"):
            files[path.relative_to(src).as_posix()] = path.read_bytes()
    files["stream_client.py"] = Path(__file__).with_name("client.py").read_bytes()
    return files


def build_addon_zip(out, *, layout: str = "extension") -> Path:
    """Write the add-on zip to ``out``. layout "extension": the files at the zip's top (Blender 4.2+: Get
    Extensions > Install from Disk); "legacy": inside a ``puppetcam_live/`` folder (Preferences > Add-ons >
    Install in older Blenders). Returns the path."""
    if layout not in LAYOUTS:
        raise ValueError(f"layout must be one of {', '.join(LAYOUTS)}, got {layout!r}")
    out = Path(out)
    if out.suffix.lower() != ".zip":
        raise ValueError(f"--out must name a .zip file, got {str(out)!r}")
    import io
    buf = io.BytesIO()
    prefix = "" if layout == "extension" else f"{ADDON}/"
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in addon_files().items():
            z.writestr(prefix + name, data)
    atomic_write_bytes(out, buf.getvalue())
    return out
