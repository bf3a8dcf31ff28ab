"""The live session: the stream client on its thread, and the timer on Blender's main thread that applies what
arrived. Only :func:`tick` touches bpy data, and it runs on the main thread (bpy.app.timers)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import bpy

from . import retarget
from .stream_client import StreamClient

TIMER_INTERVAL_S = 0.005  # poll five times per frame at 60 poses/s: at most 5 ms of the latency is the timer
PRESET_DIR = Path(__file__).with_name("presets")
LATENCY_KEEP = 2000  # recent stamp -> applied delays kept for the panel (and the benchmark)


def load_presets():
    """{preset id: dict} from presets/*.json; a file that is not a preset is skipped with a printed reason."""
    out = {}
    for path in sorted(PRESET_DIR.glob("*.json")):
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
            if doc.get("format") != "puppetcam_live.preset" or not isinstance(doc.get("bones"), dict):
                raise ValueError("not a puppetcam_live.preset with a 'bones' table")
        except (OSError, ValueError) as exc:
            print(f"puppetcam live: skipped preset {path.name}: {exc}")
            continue
        out[path.stem] = doc
    return out


PRESETS = load_presets()


class Session:
    """One connection's state, kept while the add-on is enabled (not saved in the .blend)."""

    def __init__(self):
        self.client = None
        self.skeleton = None
        self.session_id = None
        self.applied = 0
        self.failed_frames = 0  # pose messages saying puppetcam had no fit
        self.keys = 0
        self.last_key_frame = None
        self.last_seq = None
        self.last_pose = None
        self.origin = None
        self.errors = 0  # exceptions while applying (shown; the timer keeps running)
        self.last_error = ""
        self.note = ""  # why the last pose was not applied
        self.latencies = []  # (seq, stamp, applied_time)
        self.report = ((), (), ())

    @property
    def active(self):
        return self.client is not None and self.client.running

    def connect(self, host, port):
        self.disconnect()
        self.client = StreamClient(host, port).start()
        if not bpy.app.timers.is_registered(_timer):
            bpy.app.timers.register(_timer, first_interval=TIMER_INTERVAL_S, persistent=True)

    def disconnect(self):
        if self.client is not None:
            self.client.stop()
        self.client = None


SESSION = Session()


def mapping_for(settings, skeleton):
    """{puppet joint: bone name} of the settings' preset (the custom map saved in the .blend for CUSTOM)."""
    if settings.preset == "CUSTOM":
        return {p.joint: p.bone for p in settings.custom_map if p.joint and p.bone}
    doc = PRESETS.get(settings.preset.lower())
    if doc is None:
        return {}
    if doc.get("identity"):
        return {n: n for n in (skeleton.names if skeleton else ())}
    return dict(doc["bones"])


def update_report(settings, session=SESSION):
    arm = settings.armature
    bones = [b.name for b in arm.data.bones] if arm is not None and arm.type == "ARMATURE" else []
    session.report = retarget.mapping_report(session.skeleton, mapping_for(settings, session.skeleton), bones)


def apply_pose(settings, msg, session=SESSION):
    """Pose the target armature as ``msg`` says; returns the bone names posed (empty when it could not)."""
    arm = settings.armature
    if arm is None or arm.type != "ARMATURE":
        session.note = "choose a target armature"
        return []
    if session.skeleton is None:
        session.note = "no hello from puppetcam yet"
        return []
    mapping = {j: b for j, b in mapping_for(settings, session.skeleton).items() if b in arm.pose.bones}
    if not mapping:
        session.note = "no puppet joint maps to a bone of this armature (see the mapping)"
        return []
    current = {pb.name: pb.matrix_basis.copy() for pb in arm.pose.bones if pb.name not in mapping.values()}
    if settings.root_motion == "RELATIVE" and session.origin is None:
        session.origin = retarget.blender_positions(msg, settings.scale)[0]
    basis, _ = retarget.pose_basis(arm.data, session.skeleton, msg, mapping, scale=settings.scale,
                                   root_motion=settings.root_motion, origin=session.origin, current=current)
    for name, M in basis.items():
        arm.pose.bones[name].matrix_basis = M
    session.note = ""
    return list(basis)


def insert_keys(settings, bone_names, frame, session=SESSION):
    """Keyframe the posed bones at ``frame``: their rotation in their rotation mode, and the root's location when
    it moves. Returns how many channels were keyed."""
    arm = settings.armature
    root = mapping_for(settings, session.skeleton).get(session.skeleton.names[0]) if session.skeleton else None
    n = 0
    for name in bone_names:
        pb = arm.pose.bones[name]
        mode = pb.rotation_mode
        path = "rotation_quaternion" if mode == "QUATERNION" else "rotation_axis_angle" if mode == "AXIS_ANGLE" \
            else "rotation_euler"
        n += bool(pb.keyframe_insert(path, frame=frame, group=name))
        if name == root and settings.root_motion != "NONE":
            n += bool(pb.keyframe_insert("location", frame=frame, group=name))
    return n


def key_now(settings, session=SESSION):
    """The Key Pose button: keyframe the mapped bones as they are now, at the scene's current frame."""
    arm = settings.armature
    if arm is None or arm.type != "ARMATURE" or session.skeleton is None:
        return 0
    names = [b for b in mapping_for(settings, session.skeleton).values() if b in arm.pose.bones]
    frame = bpy.context.scene.frame_current
    n = insert_keys(settings, names, frame, session)
    session.keys += 1
    session.last_key_frame = frame
    return n


def tick(scene, session=SESSION):
    """Apply what arrived: hellos (the puppet's skeleton), key events (pose and keyframe at the current frame),
    the newest pose. Returns the number of poses and keys applied."""
    client = session.client
    if client is None:
        return 0
    settings = scene.puppetcam_live
    n = 0
    for msg in client.poll():
        kind = msg["type"]
        if kind == "hello":
            session.skeleton = retarget.PuppetSkeleton(msg)
            if msg.get("session") != session.session_id:
                session.session_id = msg.get("session")
                session.origin = None  # a new stream: relative root motion counts from its first pose
            update_report(settings, session)
        elif kind == "bye":
            session.note = msg.get("reason") or "puppetcam stopped streaming"
        elif not msg.get("ok", True):
            session.failed_frames += 1
            session.note = f"puppetcam has no fit: {msg.get('reason', '')}"
        else:
            names = apply_pose(settings, msg, session)
            if not names:
                continue
            session.last_seq = msg["seq"]
            session.last_pose = msg
            session.latencies.append((msg["seq"], msg["stamp"], time.time()))
            del session.latencies[:-LATENCY_KEEP]
            session.applied += kind == "pose"
            n += 1
            if kind == "key" and settings.key_on_event:
                insert_keys(settings, names, scene.frame_current, session)
                session.keys += 1
                session.last_key_frame = scene.frame_current
    return n


def _timer():
    session = SESSION
    if session.client is None:
        return None  # disconnected: the timer ends
    try:
        if tick(bpy.context.scene, session):
            for window in getattr(bpy.context.window_manager, "windows", ()):
                for area in window.screen.areas:
                    if area.type == "VIEW_3D":
                        area.tag_redraw()
    except Exception as exc:  # shown in the panel; the stream goes on
        session.errors += 1
        session.last_error = f"{type(exc).__name__}: {exc}"
    return TIMER_INTERVAL_S
