"""The glTF export's generated puppet: its bind pose and a box per bone, each vertex bound to one joint.

Importers build an armature from a glTF skin only when a mesh uses it (Blender, three.js, game engines), so the
export can carry this simple stand-in body. **Bind pose**: the puppet at rest (every local rotation the
identity, so every joint frame is parallel to the world's), its root placed straight above the world origin at
the height that puts the lowest joint on the floor (y = 0). **Boxes**: for each joint with a parent, a box from
the parent's joint to its own, bound to the parent (the parent's rotation is what swings that segment); for each
leaf joint a box a third of its own bone long beyond it, in its direction (the BVH export's end sites, so the
hands, feet and head have a body), bound to the leaf. A box is as wide as 0.18 times its length, kept between 1%
and 4% of the figure's height. A segment of zero length has no box. Faces are flat (4 vertices each, the face's
normal), wound counter-clockwise seen from outside as glTF wants.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.puppet import Puppet

WIDTH_OF_LENGTH = 0.18
MIN_WIDTH_OF_HEIGHT, MAX_WIDTH_OF_HEIGHT = 0.01, 0.04
LEAF_FRACTION = 1.0 / 3.0  # as the BVH export's end sites


@dataclass(frozen=True)
class PuppetMesh:
    """A triangle mesh in the bind pose (the world frame, y up, scaled).

    positions : (V, 3); normals : (V, 3) unit; joints : (V,) the puppet joint index each vertex follows;
    indices : (T * 3,) vertex indices, counter-clockwise seen from outside.
    """

    positions: np.ndarray
    normals: np.ndarray
    joints: np.ndarray
    indices: np.ndarray


def rest_positions(puppet: Puppet):
    """Joint origins (N, 3) of the rest pose in the root frame (unscaled)."""
    p = np.zeros((len(puppet.joints), 3))
    for i, j in enumerate(puppet.joints):
        if j.parent >= 0:  # parents are listed first
            p[i] = p[j.parent] + np.asarray(j.offset_m, dtype=float)
    return p


def bind_positions(puppet: Puppet, *, scale=1.0):
    """Joint origins (N, 3) of the bind pose in the world frame, times ``scale``: the rest pose with its lowest
    joint on the floor."""
    p = rest_positions(puppet)
    p[:, 1] -= p[:, 1].min()
    return p * scale


def _unit_cube_faces():
    """For the box [-1, 1] x [-1, 1] x [0, 1]: per face its normal (3,) and four corners (4, 3), counter-clockwise
    seen from outside."""
    faces = []
    square = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float)
    for k in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[k] = sign
            a1, a2 = ((k + 1) % 3, (k + 2) % 3) if sign > 0 else ((k + 2) % 3, (k + 1) % 3)
            corners = np.zeros((4, 3))
            corners[:, k] = sign
            corners[:, a1], corners[:, a2] = square[:, 0], square[:, 1]
            corners[:, 2] = (corners[:, 2] + 1) / 2  # z from [-1, 1] to [0, 1]: the box starts at the joint
            faces.append((n, corners))
    return faces


_FACES = _unit_cube_faces()


def _box(start, vector, half_width):
    """Vertices (24, 3), normals (24, 3) and triangles (36,) of a box along ``vector`` from ``start``."""
    length = np.linalg.norm(vector)
    d = vector / length
    ref = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(d, ref)
    u /= np.linalg.norm(u)
    v = np.cross(d, u)  # (u, v, d) right handed: the unit cube's winding survives the map
    M = np.stack([u * half_width, v * half_width, d * length], axis=1)
    axes = np.stack([u, v, d], axis=1)
    pos, nrm, tri = [], [], []
    for n, corners in _FACES:
        base = 4 * len(pos)
        pos.append(start + corners @ M.T)
        nrm.append(np.repeat((axes @ n)[None], 4, axis=0))
        tri.extend([base, base + 1, base + 2, base, base + 2, base + 3])
    return np.concatenate(pos), np.concatenate(nrm), np.array(tri)


def puppet_mesh(puppet: Puppet, *, scale=1.0) -> PuppetMesh:
    """The puppet's stand-in body in the bind pose (see the module's description).

    Examples
    --------
    >>> import puppetcam
    >>> from puppetcam.export.gltf_mesh import puppet_mesh
    >>> mesh = puppet_mesh(puppetcam.default_puppet())
    >>> mesh.positions.shape, mesh.indices.shape  # 14 bones and 5 leaves, 24 vertices and 12 triangles each
    ((456, 3), (684,))
    """
    joints_at = bind_positions(puppet, scale=scale)
    height = puppet.height_m * scale
    segments = []  # (start, vector, joint bound to)
    for i, j in enumerate(puppet.joints):
        if j.parent >= 0:
            segments.append((joints_at[j.parent], joints_at[i] - joints_at[j.parent], j.parent))
            if not puppet.children(i):
                segments.append((joints_at[i], (joints_at[i] - joints_at[j.parent]) * LEAF_FRACTION, i))
    pos, nrm, jnt, tri = [], [], [], []
    count = 0
    for start, vector, joint in segments:
        length = float(np.linalg.norm(vector))
        if not length > 0:
            continue
        half = 0.5 * np.clip(WIDTH_OF_LENGTH * length, MIN_WIDTH_OF_HEIGHT * height, MAX_WIDTH_OF_HEIGHT * height)
        p, n, t = _box(start, vector, half)
        pos.append(p)
        nrm.append(n)
        jnt.append(np.full(len(p), joint))
        tri.append(t + count)
        count += len(p)
    if not pos:
        return PuppetMesh(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=int), np.zeros(0, dtype=int))
    return PuppetMesh(np.concatenate(pos), np.concatenate(nrm), np.concatenate(jnt), np.concatenate(tri))
