"""``puppetcam app --stream``: the app publishes its solver's frames and every key it captures."""

import time

import numpy as np
import pytest

from app.main import start_stream
from app_helpers import make_window, wait_for_fit
from puppetcam.stream import Publisher, StreamClient


def test_the_app_streams_its_frames_and_keys(qtbot, tmp_path, puppet):
    pub = Publisher(puppet, port=0).start()
    client = StreamClient(*pub.address, retry_s=0.05).start()
    window = make_window(qtbot, tmp_path, stream=pub)
    got = []

    def seen(kind):
        got.extend(client.poll())
        assert any(m["type"] == kind for m in got)
    qtbot.waitUntil(lambda: seen("pose"), timeout=20000)
    wait_for_fit(qtbot, window)
    assert window.capture_key()
    qtbot.waitUntil(lambda: seen("key"), timeout=10000)
    key = window.document.project.timeline[0]
    k = next(m for m in got if m["type"] == "key")
    assert k["time_s"] == pytest.approx(key.time_s) and np.allclose(k["q_wxyz"], key.q_wxyz, atol=1e-6)
    assert np.allclose(k["root"]["t_m"], key.root_t_m, atol=1e-6)  # in the project's world, as the key is
    assert got[0]["type"] == "hello"
    window.stop_capture()
    window.close()
    client.stop()
    pub.close()
    assert pub.stats.sent_keys == 1 and pub.stats.sent_poses >= 1


def test_a_port_in_use_is_refused_before_the_window_opens(puppet):
    from types import SimpleNamespace
    with Publisher(puppet, port=0) as pub:
        with pytest.raises(OSError, match="the port is in use"):
            start_stream(SimpleNamespace(stream=f"127.0.0.1:{pub.port}"), puppet)
    assert start_stream(SimpleNamespace(stream=None), puppet) is None
