"""The Blender end of ``puppetcam bench stream``: run with a Python that has ``bpy`` (Blender as a module).

    BPY_PYTHON puppetcam/bench/stream_blender.py CONFIG.json

It needs bpy and the extracted add-on, not puppetcam (the Blender Python may be a virtualenv of its own).

Registers the add-on (config["addon_path"]), connects to config["port"], builds the puppet's armature from the
hello and does what Blender's event loop does with the add-on's timer: calls it, then waits its interval, until
puppetcam says bye (or config["timeout_s"]). Writes config["out"]: per applied pose its seq, stamp (when puppetcam
published it) and the time it was applied; the time each timer call took; the client's counters.
"""

import json
import sys
import time


def main(path):
    config = json.loads(open(path).read())
    import bpy

    sys.path.insert(0, config["addon_path"])
    import puppetcam_live
    from puppetcam_live import live

    puppetcam_live.register()
    scene = bpy.context.scene
    settings = scene.puppetcam_live
    settings.scale = config.get("scale", 6.0)
    live.LATENCY_KEEP = 10 ** 6
    session = live.SESSION
    session.connect("127.0.0.1", config["port"])
    deadline = time.monotonic() + config.get("timeout_s", 120.0)
    ticks = []
    received = []  # the seq of every pose the client delivered (applied or superseded by a newer one)
    session.client.on_message = lambda m: received.append(m["seq"]) if m["type"] == "pose" else None
    while time.monotonic() < deadline:
        if settings.armature is None and session.skeleton is not None:
            settings.armature = puppetcam_live.create_armature(bpy.context, session.skeleton, settings.scale)
            settings.preset = "PUPPET"
        t0 = time.perf_counter()
        n = live.tick(scene)
        if n:
            ticks.append(time.perf_counter() - t0)
        if session.note == "puppetcam stopped streaming" or session.note.startswith("bench over"):
            break
        time.sleep(live.TIMER_INTERVAL_S)
    c = session.client
    out = {"latencies": session.latencies, "received_seqs": received, "tick_s": ticks, "applied": session.applied,
           "received": c.received, "replaced": c.poses_replaced, "malformed": c.malformed,
           "timer_interval_s": live.TIMER_INTERVAL_S, "blender": bpy.app.version_string}
    session.disconnect()
    puppetcam_live.unregister()
    open(config["out"], "w").write(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1])
