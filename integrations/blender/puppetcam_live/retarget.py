"""Retargeting a puppetcam pose onto an armature by world-space bone directions (mathutils only, no bpy.context).

Everything happens in the armature's own space (the stream's world is the armature object's local space, so moving
the armature object moves the character). puppetcam's world is y-up, Blender's z-up: a puppetcam point (x, y, z)
is Blender's (x, -z, y), the matrix :data:`C` (the glTF convention; a figure facing puppetcam's +z faces Blender's
-y, the way Blender characters face).

For each mapped bone, from its puppet joint j:

1. the joint's world rotation since rest, ``B_j`` (every puppet joint's rest orientation is the world's axes, so
   its world rotation *is* its change from rest), is applied to the bone's own rest orientation;
2. then the bone is swung (the smallest rotation) so that it points where the puppet's bone of joint j points:
   from joint j to its child (the hello's ``child``), or, for a leaf such as a wrist, along the segment ending at
   it. A rig whose rest pose differs from the puppet's (a T-pose against the puppet's arms down) thus still puts
   each limb along the puppet's limb: the directions come from the puppet's joint positions, not from its local
   angles. The twist about the bone comes from step 1.

Unmapped bones keep their own pose and follow their parents. The root joint's bone may also move
(:data:`ROOT_MOTION`).
"""

from __future__ import annotations

from mathutils import Matrix, Quaternion, Vector

C = Matrix(((1.0, 0.0, 0.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0)))  # puppetcam world (y up) -> Blender (z up)
ROOT_MOTION = ("NONE", "RELATIVE", "ABSOLUTE")  # the root bone stays / moves from where it was / goes where it is
MIN_SEGMENT_M = 1e-9


class PuppetSkeleton:
    """The skeleton of a hello message: names, parent indices (-1 for the root), rest offsets (puppetcam's
    frame), the child each bone points to (an index, or None) and the puppet's height."""

    def __init__(self, hello):
        joints = hello["puppet"]["joints"]
        self.names = [j["name"] for j in joints]
        index = {n: i for i, n in enumerate(self.names)}
        self.parents = [-1 if j["parent"] is None else index[j["parent"]] for j in joints]
        self.offsets = [Vector(j["offset_m"]) for j in joints]
        self.child = []
        for i, j in enumerate(joints):
            c = j.get("child")
            if c not in index:  # (an older or other publisher: the first child listed)
                c = next((self.names[k] for k, p in enumerate(self.parents) if p == i), None)
            self.child.append(None if c is None else index[c])
        self.height_m = float(hello["puppet"]["height_m"])
        self.name = hello["puppet"].get("name", "puppet")

    def rest_positions(self):
        """Every joint at rest in puppetcam's frame (the root at the origin): list of Vector."""
        out = []
        for i, p in enumerate(self.parents):
            out.append(self.offsets[i].copy() if p < 0 else out[p] + self.offsets[i])
        return out

    def direction_ends(self, j):
        """(a, b): the puppet's bone of joint j runs from joint a to joint b (None when it has none)."""
        if self.child[j] is not None:
            return j, self.child[j]
        if self.parents[j] >= 0:
            return self.parents[j], j
        return None


def world_rotations(skeleton, msg):
    """Each joint's world rotation in Blender's axes, from the message's local quaternions: list of Matrix (3x3)."""
    root = Quaternion(msg["root"]["q_wxyz"]).to_matrix()
    R = []
    for i, q in enumerate(msg["q_wxyz"]):
        local = Quaternion(q).to_matrix()
        R.append(root @ local if skeleton.parents[i] < 0 else R[skeleton.parents[i]] @ local)
    Ct = C.transposed()
    return [C @ r @ Ct for r in R]


def blender_positions(msg, scale):
    """The message's joint positions in Blender's axes, times ``scale``: list of Vector."""
    return [(C @ Vector(p)) * scale for p in msg["positions_m"]]


def bones_parents_first(armature):
    """The armature's bones, every parent before its children."""
    out = []

    def walk(bone):
        out.append(bone)
        for child in bone.children:
            walk(child)
    for bone in armature.bones:
        if bone.parent is None:
            walk(bone)
    return out


def mapping_report(skeleton, mapping, bone_names):
    """What the panel says about a mapping: (puppet joints no bone is mapped to, mapped bones the armature lacks,
    mapping entries for joints the puppet lacks)."""
    bone_names = set(bone_names)
    unmapped = [n for n in skeleton.names if n not in mapping] if skeleton else []
    missing = sorted({b for b in mapping.values() if b not in bone_names})
    unknown = sorted(j for j in mapping if skeleton and j not in skeleton.names)
    return unmapped, missing, unknown


def pose_basis(armature, skeleton, msg, mapping, *, scale=1.0, root_motion="RELATIVE", origin=None,
               current=None):
    """The ``matrix_basis`` of every mapped bone for one pose message.

    armature : bpy.types.Armature (its bones' rest ``matrix_local``); mapping : {puppet joint: bone name};
    scale : Blender units per puppet metre; origin : with RELATIVE root motion, the root's Blender position the
    motion counts from (None: this pose's, so the bone stays); current : {bone name: matrix_basis} of the bones
    left alone (default identity). Returns ({bone name: Matrix 4x4}, root position (Vector, Blender axes)).
    """
    current = current or {}
    index = {n: i for i, n in enumerate(skeleton.names)}
    joint_of = {b: index[j] for j, b in mapping.items() if j in index}
    Bw = world_rotations(skeleton, msg)
    pos = blender_positions(msg, scale)
    root_pos = pos[0]
    pose_m = {}  # armature-space pose matrices computed so far
    out = {}
    for bone in bones_parents_first(armature):
        rest = bone.matrix_local
        if bone.parent is not None:
            base = pose_m[bone.parent.name] @ bone.parent.matrix_local.inverted() @ rest
        else:
            base = rest.copy()
        j = joint_of.get(bone.name)
        if j is None:
            pose_m[bone.name] = base @ current.get(bone.name, Matrix.Identity(4))
            continue
        A = Bw[j] @ rest.to_3x3().normalized()
        ends = skeleton.direction_ends(j)
        if ends is not None:
            d = pos[ends[1]] - pos[ends[0]]
            if d.length > MIN_SEGMENT_M * max(scale, 1e-12):
                y = Vector((A[0][1], A[1][1], A[2][1]))
                A = y.rotation_difference(d.normalized()).to_matrix() @ A
        head = base.translation.copy()
        if j == 0 and root_motion == "ABSOLUTE":
            head = root_pos.copy()
        elif j == 0 and root_motion == "RELATIVE" and origin is not None:
            head = rest.translation + (root_pos - origin)
        M = A.to_4x4()
        M.translation = head
        pose_m[bone.name] = M
        out[bone.name] = base.inverted() @ M
    return out, root_pos


def armature_edit_bones(skeleton, scale):
    """Head and tail of one bone per puppet joint for an armature built from the puppet (Blender axes, times
    ``scale``): list of (name, parent name or None, head, tail, connected). A bone runs from its joint to its
    child; a leaf continues its parent's segment by a third of its length (the root alone: upwards)."""
    rest = [(C @ p) * scale for p in skeleton.rest_positions()]
    out = []
    for j, name in enumerate(skeleton.names):
        head = rest[j]
        c = skeleton.child[j]
        if c is not None and (rest[c] - head).length > 1e-6 * scale:
            tail = rest[c].copy()
        elif skeleton.parents[j] >= 0 and (head - rest[skeleton.parents[j]]).length > 1e-6 * scale:
            tail = head + (head - rest[skeleton.parents[j]]) / 3.0
        else:
            tail = head + Vector((0.0, 0.0, 0.1 * skeleton.height_m * scale))
        parent = skeleton.parents[j]
        connected = parent >= 0 and skeleton.child[parent] == j and (rest[parent] - head).length > 0 and \
            (out[parent][3] - head).length < 1e-9 * max(scale, 1.0)
        out.append((name, None if parent < 0 else skeleton.names[parent], head, tail, connected))
    return out
