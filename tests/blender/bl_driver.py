"""Runs in a Python with ``bpy`` (Blender as a module), never in the pytest process (Qt and bpy may clash).

    python bl_driver.py CONFIG.json

Registers the add-on (from the extracted zip in config["addon_path"]), builds the armatures asked for, connects
to config["port"] and does what Blender's event loop would do with the add-on's timer: calls it every
TIMER_INTERVAL_S until the last pose asked for is applied (or config["timeout_s"]). Writes config["out"]: per
applied pose and per armature the bones' heads and tails in world space, the key channels, the client's counters.
"""

import json
import math
import sys
import time

import bpy
from mathutils import Matrix, Vector

config = json.loads(open(sys.argv[1]).read())
sys.path.insert(0, config["addon_path"])
import puppetcam_live  # noqa: E402
from puppetcam_live import live, retarget  # noqa: E402


def edit_armature(name, bones, *, rotate_z_deg=0.0):
    """An armature from (name, parent, head, tail, connected, roll) rows (Blender axes)."""
    data = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, data)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    made = {}
    for bname, parent, head, tail, connected, roll in bones:
        eb = data.edit_bones.new(bname)
        eb.head, eb.tail, eb.roll = Vector(head), Vector(tail), math.radians(roll)
        if parent:
            eb.parent = made[parent]
            eb.use_connect = connected
        made[bname] = eb
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj


def mixamo_like():
    """A Mixamo-style character in a T-pose, 1.8 units tall, with its own proportions and bone rolls."""
    m = "mixamorig:"
    rows = [(m + "Hips", None, (0, 0, 1.0), (0, 0, 1.1), False, 0),
            (m + "Spine", m + "Hips", (0, 0, 1.1), (0, 0, 1.22), True, 0),
            (m + "Spine1", m + "Spine", (0, 0, 1.22), (0, 0, 1.34), True, 0),
            (m + "Spine2", m + "Spine1", (0, 0, 1.34), (0, 0.01, 1.48), True, 5),
            (m + "Neck", m + "Spine2", (0, 0.01, 1.48), (0, 0.0, 1.58), True, 0),
            (m + "Head", m + "Neck", (0, 0.0, 1.58), (0, 0.0, 1.8), True, 0)]
    for side, sx in (("Left", 1), ("Right", -1)):
        rows += [(m + side + "Shoulder", m + "Spine2", (0.05 * sx, 0, 1.45), (0.16 * sx, 0, 1.45), False, 10),
                 (m + side + "Arm", m + side + "Shoulder", (0.16 * sx, 0, 1.45), (0.44 * sx, 0, 1.45), True, 30 * sx),
                 (m + side + "ForeArm", m + side + "Arm", (0.44 * sx, 0, 1.45), (0.70 * sx, 0, 1.45), True, -20),
                 (m + side + "Hand", m + side + "ForeArm", (0.70 * sx, 0, 1.45), (0.80 * sx, 0, 1.45), True, 0),
                 (m + side + "UpLeg", m + "Hips", (0.09 * sx, 0, 0.95), (0.09 * sx, 0.01, 0.52), False, 3),
                 (m + side + "Leg", m + side + "UpLeg", (0.09 * sx, 0.01, 0.52), (0.09 * sx, 0.03, 0.09), True, 0),
                 (m + side + "Foot", m + side + "Leg", (0.09 * sx, 0.03, 0.09), (0.09 * sx, -0.1, 0.02), True, 0)]
    drop = set(config.get("drop_bones", ()))
    return edit_armature("mixamo_like", [r for r in rows if r[0] not in drop])


def rigify_like():
    """A Rigify-metarig-style human (spine.000-.006, shoulder, upper_arm, forearm, hand, thigh, shin, foot; arms
    out and down at 45 degrees, a root bone above the hips) with DEF- names."""
    d = "DEF-"
    z = [1.0, 1.12, 1.24, 1.36, 1.5, 1.58, 1.66, 1.85]
    rows = [("root", None, (0, 0, 0), (0, -0.3, 0), False, 0)]
    for k in range(7):
        name = d + ("spine" if k == 0 else f"spine.{k:03d}")
        parent = "root" if k == 0 else d + ("spine" if k == 1 else f"spine.{k - 1:03d}")
        rows.append((name, parent, (0, 0.02 * (k % 2), z[k]), (0, 0.02 * ((k + 1) % 2), z[k + 1]), k > 0, 0))
    s = math.sqrt(0.5)
    for side, sx in (("L", 1), ("R", -1)):
        a0 = (0.18 * sx, 0.02, 1.45)
        a1 = (a0[0] + 0.3 * s * sx, 0.02, a0[2] - 0.3 * s)
        a2 = (a1[0] + 0.27 * s * sx, 0.0, a1[2] - 0.27 * s)
        a3 = (a2[0] + 0.08 * s * sx, 0.0, a2[2] - 0.08 * s)
        rows += [(f"{d}shoulder.{side}", d + "spine.003", (0.02 * sx, -0.05, 1.46), a0, False, 0),
                 (f"{d}upper_arm.{side}", f"{d}shoulder.{side}", a0, a1, False, 15 * sx),
                 (f"{d}forearm.{side}", f"{d}upper_arm.{side}", a1, a2, True, 0),
                 (f"{d}hand.{side}", f"{d}forearm.{side}", a2, a3, True, 0),
                 (f"{d}thigh.{side}", d + "spine", (0.1 * sx, 0.01, 0.98), (0.1 * sx, -0.02, 0.53), False, 0),
                 (f"{d}shin.{side}", f"{d}thigh.{side}", (0.1 * sx, -0.02, 0.53), (0.1 * sx, 0.03, 0.08), True, 0),
                 (f"{d}foot.{side}", f"{d}shin.{side}", (0.1 * sx, 0.03, 0.08), (0.1 * sx, -0.12, 0.02), True, 0)]
    return edit_armature("rigify_like", rows)


def bone_state(obj):
    bpy.context.view_layer.update()
    W = obj.matrix_world
    return {pb.name: [list(W @ pb.head), list(W @ pb.tail)] for pb in obj.pose.bones}


def key_channels(obj):
    """{bone name: sorted frames of its rotation keys} from the armature's action (Blender 4.4+ layered actions
    and older ones alike)."""
    ad = obj.animation_data
    if ad is None or ad.action is None:
        return {}
    try:
        from bpy_extras.anim_utils import action_get_channelbag_for_slot
        fcurves = action_get_channelbag_for_slot(ad.action, ad.action_slot).fcurves
    except ImportError:
        fcurves = ad.action.fcurves
    out = {}
    for fc in fcurves:
        if "rotation" in fc.data_path or "location" in fc.data_path:
            bone = fc.data_path.split('"')[1]
            out.setdefault(bone, set()).update(round(k.co[0], 3) for k in fc.keyframe_points)
    return {b: sorted(f) for b, f in out.items()}


puppetcam_live.register()
scene = bpy.context.scene
settings = scene.puppetcam_live
settings.scale = config.get("scale", 6.0)
settings.root_motion = config.get("root_motion", "ABSOLUTE")
scene.frame_current = config.get("frame", 1)
extra = {"mixamo": mixamo_like, "rigify": rigify_like}
others = []  # (preset, armature) also posed from every applied pose
for kind in config.get("rigs", []):
    others.append((kind, extra[kind]()))

live.SESSION.connect(config.get("host", "127.0.0.1"), config["port"])
# the add-on's timer, as Blender's event loop would call it (it ticks and asks to be called again)
timer_registered = bpy.app.timers.is_registered(live._timer)
timer_interval = live._timer()
out = {"applied": {}, "rigs": {k: {} for k, _ in others}, "sessions": [], "tick_errors": 0,
       "timer": [timer_registered, timer_interval]}
deadline = time.monotonic() + config.get("timeout_s", 30.0)
puppet_arm = None
last = config.get("last_seq")
while time.monotonic() < deadline:
    hello = live.SESSION.client.hello
    if puppet_arm is None and live.SESSION.skeleton is not None and config.get("puppet_armature", True):
        puppet_arm = puppetcam_live.create_armature(bpy.context, live.SESSION.skeleton, settings.scale, name="puppet")
        settings.armature = puppet_arm
        settings.preset = "PUPPET"
    seen = live.SESSION.last_seq
    try:
        live.tick(scene)
    except Exception as exc:  # the add-on's timer would catch this too; count it
        out["tick_errors"] += 1
        out["last_tick_error"] = repr(exc)
    sid = live.SESSION.session_id
    if sid and (not out["sessions"] or out["sessions"][-1] != sid):
        out["sessions"].append(sid)
    if live.SESSION.last_seq is not None and live.SESSION.last_seq != seen and puppet_arm is not None:
        key = f"{len(out['sessions'])}:{live.SESSION.last_seq}"
        out["applied"][key] = bone_state(puppet_arm)
        msg = live.SESSION.last_pose
        for kind, arm in others:
            settings.armature, settings.preset = arm, "MIXAMO" if kind == "mixamo" else "RIGIFY_DEF"
            live.apply_pose(settings, msg)
            out["rigs"][kind][key] = bone_state(arm)
        settings.armature, settings.preset = puppet_arm, "PUPPET"
    if last is not None and live.SESSION.last_seq == last and len(out["sessions"]) >= config.get("sessions", 1):
        break
    time.sleep(live.TIMER_INTERVAL_S)

c = live.SESSION.client
out["client"] = {k: getattr(c, k) for k in ("received", "malformed", "refused", "truncated", "connections",
                                             "last_error", "status")}
out["keys"] = live.SESSION.keys
out["last_key_frame"] = live.SESSION.last_key_frame
out["report"] = [list(x) for x in live.SESSION.report]
out["note"] = live.SESSION.note
if puppet_arm is not None:
    out["key_channels"] = key_channels(puppet_arm)
    if config.get("evaluate_frame") is not None:
        live.SESSION.disconnect()
        scene.frame_set(config["evaluate_frame"] + 5)
        scene.frame_set(config["evaluate_frame"])
        out["evaluated"] = bone_state(puppet_arm)
out["reports"] = {}
for kind, arm in others:
    settings.armature, settings.preset = arm, "MIXAMO" if kind == "mixamo" else "RIGIFY_DEF"
    live.update_report(settings)
    out["reports"][kind] = [list(x) for x in live.SESSION.report]
live.SESSION.disconnect()
out["timer_after_disconnect"] = live._timer()  # None: the timer ends itself
puppetcam_live.unregister()
out["unregistered"] = not hasattr(bpy.types.Scene, "puppetcam_live")
open(config["out"], "w").write(json.dumps(out))
