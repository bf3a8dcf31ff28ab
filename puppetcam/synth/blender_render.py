"""The Blender end of :func:`puppetcam.synth.blender_session.blender_rendered_session`: run with a Python that has
``bpy`` (Blender as a module).

    BPY_PYTHON puppetcam/synth/blender_render.py SCENE.json

It needs bpy, not puppetcam (the Blender Python is a virtualenv of its own). SCENE.json holds ``images``, each
with its ``path`` (the PNG to write), ``width``, ``height``, the pinhole's ``f_px``, ``cx``, ``cy``, and the figure
as ``spheres`` [centre, radius, sRGB, roughness] and ``capsules`` [end, end, radius, sRGB, roughness] in the
camera's frame (OpenCV's: x right, y down, z forward, metres); and ``background`` (sRGB), ``samples``, ``sun``
(the key light's strength). Cycles on the CPU draws each image: path-traced light, soft shading, highlights and
colour bleeding that our own rasteriser does not model, under Blender's Standard view transform (sRGB out).
"""

import json
import math
import sys


def _linear(srgb):
    return [c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in srgb]


def _setup(bpy, spec):
    scene = bpy.context.scene
    for ob in list(bpy.data.objects):
        bpy.data.objects.remove(ob, do_unlink=True)
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = int(spec.get("samples", 16))
    scene.cycles.use_denoising = False  # the path tracer's grain stays, as a webcam's noise would
    scene.cycles.max_bounces = 3
    scene.view_settings.view_transform = "Standard"  # sRGB out: AgX or Filmic would desaturate the markers
    scene.view_settings.look = "None"
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGB"
    scene.render.resolution_percentage = 100
    world = bpy.data.worlds.new("puppetcam")
    if world.node_tree is None:  # Blender before 5 makes a world's nodes only when asked
        world.use_nodes = True
    scene.world = world
    background = world.node_tree.nodes.get("Background")
    background.inputs[0].default_value = (*_linear(spec["background"]), 1.0)
    background.inputs[1].default_value = 1.0
    # a key light from above and to the left of the camera, the world's grey for the fill
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    sun.data.energy = float(spec.get("sun", 3.0))
    sun.data.angle = math.radians(5.0)
    sun.rotation_euler = (math.radians(35.0), math.radians(-30.0), 0.0)
    scene.collection.objects.link(sun)
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    camera.data.sensor_fit = "HORIZONTAL"
    camera.data.sensor_width = 36.0
    camera.data.clip_start = 0.01
    scene.collection.objects.link(camera)  # at the origin looking down -z: OpenCV's frame with y and z negated
    scene.camera = camera
    return scene, camera


def _unit_meshes(bpy):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, radius=1.0)
    sphere = bpy.context.object.data
    bpy.data.objects.remove(bpy.context.object, do_unlink=True)
    bpy.ops.mesh.primitive_cylinder_add(vertices=24, radius=1.0, depth=1.0)
    cylinder = bpy.context.object.data
    bpy.data.objects.remove(bpy.context.object, do_unlink=True)
    for mesh in (sphere, cylinder):
        for poly in mesh.polygons:
            poly.use_smooth = True
        mesh.materials.append(bpy.data.materials.new("slot"))  # each object links its own material here
    return sphere, cylinder


def main(path):
    import bpy
    from mathutils import Vector

    spec = json.loads(open(path).read())
    scene, camera = _setup(bpy, spec)
    sphere_mesh, cylinder_mesh = _unit_meshes(bpy)
    materials = {}

    def material(srgb, roughness):
        key = (tuple(round(float(c), 4) for c in srgb), float(roughness))
        if key not in materials:
            mat = bpy.data.materials.new(f"paint{len(materials)}")
            if mat.node_tree is None:
                mat.use_nodes = True
            shader = mat.node_tree.nodes.get("Principled BSDF")
            shader.inputs["Base Color"].default_value = (*_linear(key[0]), 1.0)
            shader.inputs["Roughness"].default_value = key[1]
            materials[key] = mat
        return materials[key]

    def place(mesh, location, scale, srgb, roughness, rotation=None):
        ob = bpy.data.objects.new("figure", mesh)
        ob.location = location
        if rotation is not None:
            ob.rotation_mode = "QUATERNION"
            ob.rotation_quaternion = rotation
        ob.scale = scale
        scene.collection.objects.link(ob)
        ob.material_slots[0].link = "OBJECT"
        ob.material_slots[0].material = material(srgb, roughness)

    def blender(p):  # OpenCV's camera frame to the Blender camera's
        return Vector((p[0], -p[1], -p[2]))

    for image in spec["images"]:
        for ob in [o for o in scene.collection.objects if o.name.startswith("figure")]:
            bpy.data.objects.remove(ob, do_unlink=True)
        w, h = int(image["width"]), int(image["height"])
        scene.render.resolution_x, scene.render.resolution_y = w, h
        camera.data.lens = float(image["f_px"]) * camera.data.sensor_width / w
        # Blender's shifts are in units of the larger side and its image y points up; its pixel k spans k..k+1,
        # where OpenCV's centre of pixel k is k: the principal point half a pixel further on in each direction
        camera.data.shift_x = -(float(image["cx"]) + 0.5 - w / 2) / max(w, h)
        camera.data.shift_y = (float(image["cy"]) + 0.5 - h / 2) / max(w, h)
        for centre, radius, srgb, roughness in image["spheres"]:
            place(sphere_mesh, blender(centre), (radius,) * 3, srgb, roughness)
        for a, b, radius, srgb, roughness in image["capsules"]:
            a, b = blender(a), blender(b)
            axis = b - a
            if axis.length < 1e-9:
                continue
            place(cylinder_mesh, (a + b) / 2, (radius, radius, axis.length), srgb, roughness,
                  Vector((0.0, 0.0, 1.0)).rotation_difference(axis))
            for end in (a, b):  # a capsule's round ends
                place(sphere_mesh, end, (radius,) * 3, srgb, roughness)
        scene.render.filepath = image["path"]
        bpy.ops.render.render(write_still=True)
        print("rendered", image["path"], flush=True)


if __name__ == "__main__":
    main(sys.argv[-1])
