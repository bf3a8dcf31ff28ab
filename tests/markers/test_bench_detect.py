"""`puppetcam bench detect` reports exactly the issue's keys (a tiny run: figures are not checked here)."""

import json

from puppetcam.bench.detect import KEYS
from puppetcam.cli import main


def test_bench_detect_writes_the_keys(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "detect", "--frames", "2", "--quiet", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert tuple(doc) == KEYS
    assert 0.0 <= doc["recall"] <= 1.0 and isinstance(doc["wrong_joint"], int)
    assert "ms_per_frame_640x480" in capsys.readouterr().out


def test_bench_detect_refuses_zero_frames(capsys):
    assert main(["bench", "detect", "--frames", "0"]) == 2
    assert "--frames" in capsys.readouterr().err
