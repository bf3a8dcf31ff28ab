"""Run with a Python that has the ``bpy`` module (Blender 5 from pip): ``python bpy_import.py SPEC.json OUT.json``.

SPEC lists files ``{"path", "kind": "gltf"|"bvh", "frames": [...], "mesh_frames": [...]}``; each is imported with
Blender's own importer into an empty scene, and OUT gets per file: the objects (name, type), the armature's bone
names, every pose bone's head in world space at each of ``frames`` and, at ``mesh_frames``, the world positions of
the vertices of every mesh the armature deforms. The BVH's first frame is Blender's frame 1 (its importer starts
no earlier), a glTF's time t is frame t * fps. Both importers turn the files' y-up into Blender's z-up; the
positions are written back in the file's axes, (x, y, z) = (X, Z, -Y), so the test compares like with like.
A separate process: importing bpy beside Qt in the test process is asking for trouble, and the Python with bpy is
another virtualenv (bpy pins numpy < 2: ``bpy_python.py``). Needs nothing but bpy.
"""

import json
import sys

import bpy


def _back(v):
    return [v.x, v.z, -v.y]


def read(entry):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    if entry["kind"] == "gltf":
        bpy.ops.import_scene.gltf(filepath=entry["path"])
    else:
        bpy.ops.import_anim.bvh(filepath=entry["path"], axis_forward="-Z", axis_up="Y", global_scale=1.0,
                                frame_start=1, use_fps_scale=False, update_scene_fps=True,
                                update_scene_duration=True, rotate_mode="NATIVE")
    objects = [[o.name, o.type] for o in scene.objects]
    arms = [o for o in scene.objects if o.type == "ARMATURE"]
    out = {"objects": objects, "fps": scene.render.fps / scene.render.fps_base, "armatures": len(arms)}
    if not arms:
        return out
    arm = arms[0]
    out["bones"] = [b.name for b in arm.data.bones]
    out["frame_range"] = list(arm.animation_data.action.frame_range) if arm.animation_data else None
    meshes = [o for o in scene.objects if o.type == "MESH"
              and any(m.type == "ARMATURE" and m.object == arm for m in o.modifiers)]
    out["skinned_meshes"] = [o.name for o in meshes]
    out["frames"] = {}
    for f in entry["frames"]:
        scene.frame_set(int(f))
        out["frames"][str(f)] = {pb.name: _back(arm.matrix_world @ pb.head) for pb in arm.pose.bones}
    out["mesh_frames"] = {}
    for f in entry.get("mesh_frames", []):
        scene.frame_set(int(f))
        depsgraph = bpy.context.evaluated_depsgraph_get()
        vertices = []
        for o in meshes:
            ev = o.evaluated_get(depsgraph)
            mesh = ev.to_mesh()
            vertices += [_back(ev.matrix_world @ v.co) for v in mesh.vertices]
            ev.to_mesh_clear()
        out["mesh_frames"][str(f)] = vertices
    return out


def main():
    spec_path, out_path = sys.argv[1:3]
    with open(spec_path) as fh:
        spec = json.load(fh)
    report = {"blender": bpy.app.version_string, "files": {}}
    for entry in spec["files"]:
        report["files"][entry["path"]] = read(entry)
    with open(out_path, "w") as fh:
        json.dump(report, fh)


if __name__ == "__main__":
    main()
