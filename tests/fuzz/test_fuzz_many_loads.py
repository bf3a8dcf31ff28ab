"""10,000 loads of mutated calibration YAML in one process: a parser that corrupts memory aborts a few hundred
loads in (OpenCV's FileStorage did: ``free(): invalid next size``), so the loads run in a subprocess whose
return code tells an abort from a clean end."""

import ast
import subprocess
import sys
from pathlib import Path

import measure_readers

LOADS = 10_000


def test_ten_thousand_loads_of_mutated_calibration_files_in_one_process():
    out = subprocess.run([sys.executable, "-c", measure_readers.LOADS_CHILD, str(Path(__file__).parent), str(LOADS)],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, f"return code {out.returncode}: {out.stderr[-600:]}"
    counts = ast.literal_eval(out.stdout.strip().splitlines()[-1])
    assert set(counts) <= {"ok", "refused"}, counts  # nothing but FileFormatError escaped
    assert sum(counts.values()) == LOADS and counts["refused"] > LOADS // 2 and counts.get("ok", 0) > 0
