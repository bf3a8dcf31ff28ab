"""The timeline, project and export stages stay headless and import no later stage (nor the GUI)."""

import json
import subprocess
import sys


def test_timeline_project_export_layering():
    code = (
        "import sys, json\n"
        "import puppetcam.timeline\n"
        "after_timeline = sorted(m for m in sys.modules if m.startswith('puppetcam.'))\n"
        "import puppetcam.project, puppetcam.export.bvh, puppetcam.export.gltf, puppetcam.export.tables\n"
        "import puppetcam.cli.export\n"
        "print(json.dumps({'timeline': after_timeline, 'all': sorted(sys.modules)}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    found = json.loads(out.stdout.strip().splitlines()[-1])
    later = ("puppetcam.project", "puppetcam.export", "puppetcam.cli", "puppetcam.capture", "puppetcam.markers")
    assert not [m for m in found["timeline"] if m.startswith(later)], found["timeline"]
    assert not [m for m in found["all"] if m.split(".")[0] in ("PyQt6", "PyQt5", "PySide6", "bpy")]
