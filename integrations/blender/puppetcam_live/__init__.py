"""puppetcam live: the posed puppet on a Blender armature, live, and its keys on Blender's timeline.

Sidebar (N) > Puppetcam in the 3D view: connect to puppetcam (``puppetcam replay ... --stream 9350`` or the
app's ``--stream``), pick the target armature and a bone mapping (the puppet's own names, Rigify's metarig or DEF
bones, Mixamo, or a custom map saved with the .blend); a key made in puppetcam, the Key Pose button or Ctrl+Alt+K
keyframes the mapped bones at the current frame. The stream is received on a thread and applied on the main
thread by a timer, so Blender stays responsive; it reconnects by itself when puppetcam stops and starts again.
The protocol is docs/stream.md of puppetcam.
"""

bl_info = {
    "name": "puppetcam live",
    "author": "puppetcam",
    "version": (0, 1, 0),
    "blender": (4, 2, 0),
    "location": "3D View > Sidebar > Puppetcam",
    "description": "Stream a physical puppet's pose from puppetcam onto an armature and key it",
    "category": "Animation",
}

import bpy  # noqa: E402
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty,  # noqa: E402
                       PointerProperty, StringProperty)

from . import live, retarget  # noqa: E402
from .stream_client import DEFAULT_PORT, VERSION  # noqa: E402


def _preset_items(self, context):
    items = [(k.upper(), doc.get("label", k), doc.get("description", "")) for k, doc in live.PRESETS.items()]
    return items + [("CUSTOM", "Custom map", "The joint -> bone pairs below, saved with the .blend")]


def _changed(self, context):
    live.update_report(self)


class PUPPETCAM_PG_pair(bpy.types.PropertyGroup):
    joint: StringProperty(name="Joint", description="A puppet joint (as puppetcam names it)", update=_changed)
    bone: StringProperty(name="Bone", description="The target armature's bone it drives", update=_changed)


def _is_armature(self, obj):
    return obj.type == "ARMATURE"


class PUPPETCAM_PG_settings(bpy.types.PropertyGroup):
    host: StringProperty(name="Host", default="127.0.0.1", description="Where puppetcam streams (this computer)")
    port: IntProperty(name="Port", default=DEFAULT_PORT, min=1, max=65535,
                      description="puppetcam's --stream port")
    armature: PointerProperty(name="Armature", type=bpy.types.Object, poll=_is_armature, update=_changed,
                              description="The character's armature the puppet drives")
    preset: EnumProperty(name="Mapping", items=_preset_items, update=_changed,
                         description="Which puppet joint drives which bone")
    custom_map: CollectionProperty(type=PUPPETCAM_PG_pair)
    custom_index: IntProperty()
    scale: FloatProperty(name="Scale", default=1.0, min=1e-4, max=1e4,
                         description="Blender units per puppet metre (a 30 cm puppet driving a 1.8 m character: 6)")
    root_motion: EnumProperty(name="Root motion", default="RELATIVE", items=[
        ("NONE", "None", "The root bone turns but stays where it is"),
        ("RELATIVE", "Relative", "The root bone moves as the puppet moves, from where it stands"),
        ("ABSOLUTE", "Absolute", "The root bone goes where the puppet is in puppetcam's world (camera-relative)")])
    key_on_event: BoolProperty(name="Key on puppetcam keys", default=True,
                               description="A key made in puppetcam keyframes the mapped bones at the current frame")


def _settings(context):
    return context.scene.puppetcam_live


class PUPPETCAM_OT_connect(bpy.types.Operator):
    bl_idname = "puppetcam.connect"
    bl_label = "Connect"
    bl_description = "Receive puppetcam's pose stream (reconnects by itself when it stops and starts)"

    def execute(self, context):
        s = _settings(context)
        live.SESSION.connect(s.host, s.port)
        return {"FINISHED"}


class PUPPETCAM_OT_disconnect(bpy.types.Operator):
    bl_idname = "puppetcam.disconnect"
    bl_label = "Disconnect"

    def execute(self, context):
        live.SESSION.disconnect()
        return {"FINISHED"}


class PUPPETCAM_OT_key_pose(bpy.types.Operator):
    bl_idname = "puppetcam.key_pose"
    bl_label = "Key Pose"
    bl_description = "Keyframe the mapped bones as they are now at the current frame"

    def execute(self, context):
        s = _settings(context)
        if s.armature is None or live.SESSION.skeleton is None:
            self.report({"WARNING"}, "choose an armature and connect to puppetcam first")
            return {"CANCELLED"}
        n = live.key_now(s)
        self.report({"INFO"}, f"keyed {n} channels at frame {context.scene.frame_current}")
        return {"FINISHED"}


def create_armature(context, skeleton, scale, name=None):
    """An armature with one bone per puppet joint, named as the puppet's joints, at ``scale``; returns the
    object (linked to the scene, active)."""
    data = bpy.data.armatures.new(name or skeleton.name)
    obj = bpy.data.objects.new(name or skeleton.name, data)
    context.scene.collection.objects.link(obj)
    context.view_layer.objects.active = obj
    obj.select_set(True)
    bpy.ops.object.mode_set(mode="EDIT")
    made = {}
    for bname, parent, head, tail, connected in retarget.armature_edit_bones(skeleton, scale):
        eb = data.edit_bones.new(bname)
        eb.head, eb.tail = head, tail
        if parent is not None:
            eb.parent = made[parent]
            eb.use_connect = connected
        made[bname] = eb
    bpy.ops.object.mode_set(mode="OBJECT")
    for pb in obj.pose.bones:
        pb.rotation_mode = "QUATERNION"
    return obj


class PUPPETCAM_OT_create_armature(bpy.types.Operator):
    bl_idname = "puppetcam.create_armature"
    bl_label = "Create Armature from Puppet"
    bl_description = "An armature with the puppet's own skeleton (needs the stream's hello), driven 1:1"

    height: FloatProperty(name="Height", default=1.8, min=0.01, description="The armature's standing height")

    def execute(self, context):
        sk = live.SESSION.skeleton
        if sk is None:
            self.report({"WARNING"}, "connect to puppetcam first: its hello carries the skeleton")
            return {"CANCELLED"}
        s = _settings(context)
        s.scale = self.height / sk.height_m
        s.armature = create_armature(context, sk, s.scale)
        s.preset = "PUPPET"
        return {"FINISHED"}


class PUPPETCAM_OT_copy_preset(bpy.types.Operator):
    bl_idname = "puppetcam.copy_preset"
    bl_label = "Copy to Custom Map"
    bl_description = "Start a custom map (saved with the .blend) from the chosen preset"

    def execute(self, context):
        s = _settings(context)
        mapping = live.mapping_for(s, live.SESSION.skeleton)
        s.custom_map.clear()
        for joint, bone in mapping.items():
            pair = s.custom_map.add()
            pair.joint, pair.bone = joint, bone
        s.preset = "CUSTOM"
        return {"FINISHED"}


class PUPPETCAM_OT_pair_add(bpy.types.Operator):
    bl_idname = "puppetcam.pair_add"
    bl_label = "Add Pair"

    def execute(self, context):
        _settings(context).custom_map.add()
        return {"FINISHED"}


class PUPPETCAM_OT_pair_remove(bpy.types.Operator):
    bl_idname = "puppetcam.pair_remove"
    bl_label = "Remove Pair"

    def execute(self, context):
        s = _settings(context)
        if 0 <= s.custom_index < len(s.custom_map):
            s.custom_map.remove(s.custom_index)
        return {"FINISHED"}


class PUPPETCAM_UL_pairs(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0):
        row = layout.row(align=True)
        row.prop(item, "joint", text="")
        arm = data.armature
        if arm is not None:
            row.prop_search(item, "bone", arm.data, "bones", text="")
        else:
            row.prop(item, "bone", text="")


class PUPPETCAM_PT_live(bpy.types.Panel):
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Puppetcam"
    bl_label = "puppetcam live"

    def draw(self, context):
        s = _settings(context)
        session = live.SESSION
        layout = self.layout
        row = layout.row(align=True)
        row.prop(s, "host", text="")
        row.prop(s, "port", text="")
        if session.active:
            layout.operator("puppetcam.disconnect", icon="CANCEL")
        else:
            layout.operator("puppetcam.connect", icon="PLAY")
        client = session.client
        box = layout.box()
        if client is None:
            box.label(text="not connected")
        else:
            box.label(text=client.status[:80])
            box.label(text=f"poses {session.applied} applied of {client.received} received, keys {session.keys}")
            if client.malformed or client.truncated:
                box.label(text=f"skipped {client.malformed} malformed message(s)", icon="ERROR")
            if client.refused:
                box.label(text=f"refused {client.refused}: newer protocol (this add-on: v{VERSION})", icon="ERROR")
            if client.last_error:
                box.label(text=client.last_error[:100])
        if session.note:
            box.label(text=session.note[:100], icon="INFO")
        if session.errors:
            box.label(text=f"{session.errors} error(s): {session.last_error[:80]}", icon="ERROR")
        layout.prop(s, "armature")
        layout.prop(s, "preset")
        unmapped, missing, unknown = session.report
        if unmapped:
            layout.label(text=f"joints not mapped: {', '.join(unmapped)}"[:120], icon="ERROR")
        if missing:
            layout.label(text=f"bones not in the armature: {', '.join(missing)}"[:120], icon="ERROR")
        if unknown:
            layout.label(text=f"joints the puppet lacks: {', '.join(unknown)}"[:120], icon="ERROR")
        if s.preset == "CUSTOM":
            layout.template_list("PUPPETCAM_UL_pairs", "", s, "custom_map", s, "custom_index", rows=4)
            row = layout.row(align=True)
            row.operator("puppetcam.pair_add", text="Add")
            row.operator("puppetcam.pair_remove", text="Remove")
        else:
            layout.operator("puppetcam.copy_preset")
        layout.prop(s, "scale")
        layout.prop(s, "root_motion")
        layout.prop(s, "key_on_event")
        layout.operator("puppetcam.key_pose", icon="KEYFRAME")
        layout.operator("puppetcam.create_armature", icon="ARMATURE_DATA")


CLASSES = (PUPPETCAM_PG_pair, PUPPETCAM_PG_settings, PUPPETCAM_OT_connect, PUPPETCAM_OT_disconnect,
           PUPPETCAM_OT_key_pose, PUPPETCAM_OT_create_armature, PUPPETCAM_OT_copy_preset, PUPPETCAM_OT_pair_add,
           PUPPETCAM_OT_pair_remove, PUPPETCAM_UL_pairs, PUPPETCAM_PT_live)
_keymaps = []


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.puppetcam_live = PointerProperty(type=PUPPETCAM_PG_settings)
    kc = bpy.context.window_manager.keyconfigs.addon
    if kc is not None:  # (None in a background Blender)
        km = kc.keymaps.new(name="3D View", space_type="VIEW_3D")
        _keymaps.append((km, km.keymap_items.new("puppetcam.key_pose", "K", "PRESS", ctrl=True, alt=True)))


def unregister():
    live.SESSION.disconnect()
    for km, kmi in _keymaps:
        km.keymap_items.remove(kmi)
    _keymaps.clear()
    del bpy.types.Scene.puppetcam_live
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
