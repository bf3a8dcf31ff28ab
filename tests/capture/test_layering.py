"""The capture and calibration layers stay headless and import no later pipeline stage."""

import json
import subprocess
import sys


def test_capture_and_calibration_import_no_qt_and_no_later_stage():
    code = (
        "import sys, json\n"
        "import puppetcam.capture\n"
        "capture_mods = sorted(m for m in sys.modules if m.startswith('puppetcam.'))\n"
        "import puppetcam.calibration, puppetcam.progress, puppetcam.cli.record, puppetcam.cli.calibrate\n"
        "print(json.dumps({'capture': capture_mods, 'qt': sorted(m for m in sys.modules if 'Qt' in m)}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60)
    found = json.loads(out.stdout.strip().splitlines()[-1])
    assert found["qt"] == []
    later = ("puppetcam.markers", "puppetcam.model", "puppetcam.solve", "puppetcam.timeline", "puppetcam.export")
    assert not [m for m in found["capture"] if m.startswith(later)], found["capture"]
