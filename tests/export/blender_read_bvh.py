"""Run inside Blender (``blender -b --factory-startup --python blender_read_bvh.py -- OUT.json IN.bvh...``):
import each BVH with Blender's own importer and write every bone's head in world space, per frame, as JSON.

Blender's importer turns the file's y-up into its z-up (axis_forward='-Z', axis_up='Y'); the positions are
written back in the file's axes (x, y, z) = (X, Z, -Y) so the test compares like with like. Blender 3.4's
importer opens the file with mode 'rU', which Python 3.11 rejects; the script patches that one call.
"""

import builtins
import json
import sys

import bpy
import io_anim_bvh.import_bvh as import_bvh


def _open_without_U(file, mode="r", *args, **kwargs):
    # Debian's Blender 3.4 runs on Python 3.11, where its BVH importer's open(path, 'rU') is an error
    return builtins.open(file, mode.replace("U", ""), *args, **kwargs)


import_bvh.open = _open_without_U

argv = sys.argv[sys.argv.index("--") + 1:]
out_path, files = argv[0], argv[1:]
report = {"blender": bpy.app.version_string, "files": {}}
for path in files:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_anim.bvh(filepath=path, axis_forward="-Z", axis_up="Y", global_scale=1.0, frame_start=1,
                            use_fps_scale=False, update_scene_fps=True, update_scene_duration=True,
                            rotate_mode="NATIVE")
    arm = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
    scene = bpy.context.scene
    start, end = (int(round(v)) for v in arm.animation_data.action.frame_range)
    frames = []
    for f in range(start, end + 1):
        scene.frame_set(f)
        bones = {}
        for pb in arm.pose.bones:
            p = arm.matrix_world @ pb.head
            bones[pb.name] = [p.x, p.z, -p.y]
        frames.append(bones)
    report["files"][path] = {"fps": scene.render.fps / scene.render.fps_base, "frame_start": start,
                             "frame_end": end, "frames": frames,
                             "rotation_modes": sorted({pb.rotation_mode for pb in arm.pose.bones})}
with open(out_path, "w") as fh:
    json.dump(report, fh)
