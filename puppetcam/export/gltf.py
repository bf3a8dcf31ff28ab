"""glTF 2.0 export (.gltf with the buffer embedded as base64 or in a .bin beside it, or binary .glb).

One node per joint, parented like the puppet, each with its rest offset as translation (times the export
scale); the root node's animation carries the figure's placement in the world frame (y up, as glTF wants). One
animation with a rotation channel per joint (quaternions, stored x, y, z, w as glTF orders them: the only place
puppetcam writes that order) and a translation channel for the root.

**Skin.** The joint nodes are a glTF skin (``skins[0]``: the joints in puppet order, the root as ``skeleton``, an
inverse bind matrix per joint) and, with ``mesh=True`` (the default), a generated body bound to it
(:mod:`puppetcam.export.gltf_mesh`: a box per bone, every vertex following one joint, ``JOINTS_0``/``WEIGHTS_0``
and normals) on a node of its own at the scene's root, as glTF asks of a skinned mesh. Blender 5's importer makes
an armature of the skin with or without the mesh (of joint nodes without a skin it made empties); three.js and
game engines show a skeleton only through a skinned mesh. ``mesh=False`` leaves the body out (the validator then
notes the skin as possibly unused, an info). The nodes' own transforms are the bind pose (the rest pose standing
on the floor), so a viewer that does not play the animation shows the figure at rest, its body in place.

**Interpolation.** A glTF sampler has one interpolation for all its keys, a puppetcam key one per segment:

* every segment ``stepped`` -> the keys themselves with ``STEP``;
* every segment ``linear`` -> the keys themselves with ``LINEAR`` (glTF's LINEAR rotation is slerp, as puppetcam's);
* otherwise (any ``smooth`` segment, or a mix) -> the animation sampled at ``fps`` with ``LINEAR``, plus a sample
  at every key and one 0.1 ms before the end of each stepped segment, so steps stay steps. glTF's
  ``CUBICSPLINE`` is not used: it interpolates quaternion components and renormalises, a different curve from
  puppetcam's cubic on the rotation group, while samples reproduce puppetcam's curve at every frame.

``sampling="sampled"`` always samples. Data is float32, tightly packed, every view 4-byte aligned; time accessors
carry min/max; quaternions are unit length and sign-continuous from key to key, so slerp takes the short way.

A value float32 cannot hold (a position beyond 3.4e38 after scaling, a NaN) is refused with a ValueError naming the
joint and the time, before anything is written; fps, height_m and the number of samples are bounded as
:mod:`puppetcam.export.common` says (the sample count only matters when the animation is sampled).
"""

from __future__ import annotations

import base64
import json
import math
import os
import struct
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

import numpy as np

from .. import __version__
from ..fileio import atomic_write_bytes, atomic_write_text
from ..model.batch_rotations import concatenate_quaternions, normalise_quaternions, smooth_quaternion_trajectory
from ..timeline import Timeline
from .common import DEFAULT_FPS, check_finite, check_fps, check_frames, export_scale
from .gltf_mesh import bind_positions, puppet_mesh
from .names import joint_names

FLOAT, UNSIGNED_BYTE, UNSIGNED_SHORT, UNSIGNED_INT = 5126, 5121, 5123, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963  # bufferView targets of vertex attributes and of indices
SAMPLINGS = ("auto", "sampled")
STEP_EDGE_S = 1e-4  # a stepped segment's last sample, this long before the next key


@dataclass(frozen=True)
class GltfAsset:
    """A glTF file before serialisation: the JSON document (its buffer without a uri yet) and the binary buffer."""

    document: dict
    buffer: bytes


def _pad4(data: bytes, fill=b"\0"):
    return data + fill * (-len(data) % 4)


def _choose(timeline: Timeline, sampling):
    if sampling not in SAMPLINGS:
        raise ValueError(f"sampling must be one of {', '.join(SAMPLINGS)}, got {sampling!r}")
    keys = timeline.keys
    modes = {k.interpolation for k in keys[:-1]}
    if sampling == "auto" and len(keys) >= 1 and modes <= {"stepped"}:
        return "STEP"
    if sampling == "auto" and modes == {"linear"}:
        hinge = np.array([k.hinge_rad for k in keys])
        if np.all(np.abs(np.diff(hinge, axis=0)) < math.pi):  # slerp of the hinge turns the same way as its angle
            return "LINEAR"
    return "SAMPLED"


def _sample_times(timeline: Timeline, fps):
    """The frames at ``fps``, every key's own time, and for each stepped segment a time just before its end (so
    LINEAR between samples holds the step instead of smearing it over a frame)."""
    fps = check_fps(fps)
    check_frames(timeline, fps, kind="glb")  # before the grid is made
    grid = timeline.sample_times(fps)
    keys = timeline.keys
    extra = [k.time_s for k in keys]
    extra += [b.time_s - STEP_EDGE_S for a, b in zip(keys[:-1], keys[1:])
              if a.interpolation == "stepped" and b.time_s - a.time_s > 2 * STEP_EDGE_S]
    t = np.unique(np.concatenate([grid, extra]))
    keep = np.concatenate([[True], np.diff(t) > 0.5 * STEP_EDGE_S])  # drop near-duplicates, keys win
    is_key = np.isin(t, [k.time_s for k in keys])
    for n in np.nonzero(~keep)[0]:
        if is_key[n]:  # keep the key, drop the grid time just before it
            keep[n], keep[n - 1] = True, False
    return t[keep]


def gltf_asset(timeline: Timeline, *, fps=DEFAULT_FPS, scale=1.0, sampling="auto", mesh=True,
               names="puppet") -> GltfAsset:
    puppet = timeline.puppet
    node_names = joint_names(puppet, names)
    mode = _choose(timeline, sampling)
    times_s = _sample_times(timeline, fps) if mode == "SAMPLED" else timeline.times
    check_frames(timeline, fps, kind="glb", frames=len(times_s))
    samples = timeline.evaluate(times_s)
    times = samples.times.astype(np.float32)
    if np.any(np.diff(times) <= 0):
        raise ValueError("key times too close together for glTF's float32 times")
    N = len(puppet.joints)
    # joint rotations, the root's combined with its placement: the root node is the pelvis in the world
    q_wxyz = np.array(samples.q_wxyz)
    q_wxyz[:, 0] = concatenate_quaternions(samples.root_q_wxyz, samples.q_wxyz[:, 0])
    q_xyzw = smooth_quaternion_trajectory(normalise_quaternions(q_wxyz))[..., [1, 2, 3, 0]].astype(np.float32)
    with np.errstate(over="ignore"):  # too large for float32: refused by name just below
        root_t = (samples.root_t_m * scale).astype(np.float32)
        offsets = (np.array([j.offset_m for j in puppet.joints], dtype=float) * scale).astype(np.float32)
    names = puppet.joint_names
    check_finite(np.concatenate([q_xyzw.reshape(len(times), -1), root_t,
                                 np.broadcast_to(offsets.reshape(1, -1), (len(times), offsets.size))], axis=1),
                 what="glTF (float32, at most 3.4e38)", times_s=samples.times,
                 columns=[f"the rotation of {n}" for n in names for _ in range(4)]
                 + [f"the position of {names[0]}"] * 3 + [f"the offset of {n}" for n in names for _ in range(3)])

    chunks, views, accessors = [], [], []

    def add_view(data: bytes, target=None):
        offset = sum(len(c) for c in chunks)
        chunks.append(_pad4(data))
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(data)})
        if target is not None:
            views[-1]["target"] = target
        return len(views) - 1

    def add_accessor(view, array, kind, minmax=False, component=FLOAT):
        acc = {"bufferView": view, "componentType": component, "count": int(array.shape[0]), "type": kind}
        if minmax:
            a = array.reshape(array.shape[0], -1)
            acc["min"] = [float(v) for v in a.min(axis=0)]
            acc["max"] = [float(v) for v in a.max(axis=0)]
        accessors.append(acc)
        return len(accessors) - 1

    time_acc = add_accessor(add_view(times.tobytes()), times, "SCALAR", minmax=True)
    interp = "STEP" if mode == "STEP" else "LINEAR"
    samplers, channels = [], []
    for i in range(N):
        acc = add_accessor(add_view(np.ascontiguousarray(q_xyzw[:, i]).tobytes()), q_xyzw[:, i], "VEC4")
        samplers.append({"input": time_acc, "output": acc, "interpolation": interp})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": i, "path": "rotation"}})
    acc = add_accessor(add_view(root_t.tobytes()), root_t, "VEC3")
    samplers.append({"input": time_acc, "output": acc, "interpolation": interp})
    channels.append({"sampler": len(samplers) - 1, "target": {"node": 0, "path": "translation"}})

    # the nodes' own transforms: the bind pose (rest rotations are the identity, glTF's default)
    bind_at = bind_positions(puppet, scale=scale).astype(np.float32)
    nodes = []
    for i, j in enumerate(puppet.joints):
        node = {"name": node_names[i], "translation": [float(v) for v in (bind_at[0] if i == 0 else offsets[i])]}
        kids = list(puppet.children(i))
        if kids:
            node["children"] = kids
        nodes.append(node)
    # the inverse bind matrices: every joint frame is parallel to the world's at bind, so each is a translation
    # by minus the joint's bind position (column major, as glTF stores a MAT4)
    ibm = np.tile(np.eye(4, dtype=np.float32), (N, 1, 1))
    ibm[:, :3, 3] = -bind_positions(puppet, scale=scale)
    ibm_cols = np.ascontiguousarray(ibm.transpose(0, 2, 1))
    skin = {"name": puppet.name, "joints": list(range(N)), "skeleton": 0,
            "inverseBindMatrices": add_accessor(add_view(ibm_cols.tobytes()), ibm_cols, "MAT4")}
    scene_nodes = [0]
    meshes = []
    body = puppet_mesh(puppet, scale=scale) if mesh else None
    if body is not None and len(body.indices):
        meshes.append({"name": f"{puppet.name} body", "primitives": [_primitive(body, N, add_view, add_accessor)]})
        nodes.append({"name": f"{puppet.name} body", "mesh": 0, "skin": 0})
        scene_nodes.append(len(nodes) - 1)
    buffer = b"".join(chunks)
    doc = {
        "asset": {"version": "2.0", "generator": f"puppetcam {__version__}",
                  # version 2: the joints are a skin, the nodes' own transforms the bind pose, the body a mesh
                  "extras": {"format": "puppetcam.gltf", "version": 2, "puppet": puppet.name,
                             "interpolation": mode.lower(), "fps": float(fps) if mode == "SAMPLED" else None,
                             "scale": scale, "world": "y up, metres times scale", "body": bool(meshes)}},
        "scene": 0,
        "scenes": [{"name": puppet.name, "nodes": scene_nodes}],
        "nodes": nodes,
        "skins": [skin],
        "animations": [{"name": "puppetcam", "samplers": samplers, "channels": channels}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(buffer)}],
    }
    if meshes:
        doc["meshes"] = meshes
    return GltfAsset(doc, buffer)


def _primitive(body, n_joints, add_view, add_accessor):
    """The body's triangles: positions (with the bounds glTF requires), normals, one joint per vertex with
    weight 1 (the other three slots joint 0 with weight 0: the validator warns of a zero weight on another joint)."""
    positions = body.positions.astype(np.float32)
    normals = body.normals.astype(np.float32)
    V = len(positions)
    jtype, jcomp = (np.uint8, UNSIGNED_BYTE) if n_joints <= 256 else (np.uint16, UNSIGNED_SHORT)
    joints = np.zeros((V, 4), jtype)
    joints[:, 0] = body.joints
    weights = np.zeros((V, 4), np.float32)
    weights[:, 0] = 1.0
    itype, icomp = (np.uint16, UNSIGNED_SHORT) if V < 65535 else (np.uint32, UNSIGNED_INT)
    indices = body.indices.astype(itype)
    attributes = {
        "POSITION": add_accessor(add_view(positions.tobytes(), ARRAY_BUFFER), positions, "VEC3", minmax=True),
        "NORMAL": add_accessor(add_view(normals.tobytes(), ARRAY_BUFFER), normals, "VEC3"),
        "JOINTS_0": add_accessor(add_view(joints.tobytes(), ARRAY_BUFFER), joints, "VEC4", component=jcomp),
        "WEIGHTS_0": add_accessor(add_view(weights.tobytes(), ARRAY_BUFFER), weights, "VEC4"),
    }
    return {"attributes": attributes, "mode": 4,
            "indices": add_accessor(add_view(indices.tobytes(), ELEMENT_ARRAY_BUFFER), indices, "SCALAR",
                                    component=icomp)}


def glb_bytes(asset: GltfAsset) -> bytes:
    """The binary glTF container: header, JSON chunk (space padded), BIN chunk (zero padded)."""
    js = _pad4(json.dumps(asset.document, separators=(",", ":")).encode("utf-8"), b" ")
    binary = _pad4(asset.buffer)
    total = 12 + 8 + len(js) + 8 + len(binary)
    return (struct.pack("<III", 0x46546C67, 2, total) + struct.pack("<II", len(js), 0x4E4F534A) + js
            + struct.pack("<II", len(binary), 0x004E4942) + binary)


def write_gltf(path: str | os.PathLike, timeline: Timeline, *, fps: float = DEFAULT_FPS,
               height_m: float | None = None, sampling: str = "auto", embed: bool = True,
               mesh: bool = True, names: str = "puppet") -> list[Path]:
    """Write ``timeline`` as a glTF 2.0 skinned animation, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Ending in ``.glb`` (binary) or ``.gltf`` (JSON).
    timeline : Timeline
        The keys to export.
    fps : float, default 30
        The sampling rate where the animation is sampled (see ``sampling``).
    height_m : float, optional
        Scale the figure to this standing height in metres (default: the puppet's own size).
    sampling : {"auto", "sampled"}, default "auto"
        Store the keys with glTF's own interpolation where it reproduces them, or samples at ``fps``
        (see :func:`gltf_asset`).
    embed : bool, default True
        For ``.gltf``: the buffer embedded as base64, or (False) in ``NAME.bin`` beside it.
    mesh : bool, default True
        Add the generated body bound to the skin (a box per bone), which importers need to make an armature;
        False writes the skin and the animated joint nodes alone.
    names : {"puppet", "mixamo", "mixamorig"}, default "puppet"
        The joint nodes' (and so the bones') names, as :func:`puppetcam.export.write_bvh` takes them.

    Returns
    -------
    list of pathlib.Path
        The files written.

    Raises
    ------
    ValueError
        Before anything is written, for a suffix other than .gltf/.glb, an empty timeline, an fps, height_m or
        sample count out of bounds (:mod:`puppetcam.export.common`) or a value float32 cannot hold.

    Examples
    --------
    >>> import puppetcam
    >>> from puppetcam.model import rest_pose
    >>> from puppetcam.timeline import keyframe_from_pose
    >>> puppet = puppetcam.default_puppet()
    >>> timeline = puppetcam.Timeline(puppet, [keyframe_from_pose(0.0, rest_pose(puppet)),
    ...                                        keyframe_from_pose(1.0, rest_pose(puppet))])
    >>> [p.name for p in puppetcam.export.write_gltf("rest.glb", timeline)]
    ['rest.glb']
    >>> [p.name for p in puppetcam.export.write_gltf("rest.gltf", timeline, embed=False)]
    ['rest.gltf', 'rest.bin']
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gltf", ".glb"):
        raise ValueError(f"{path}: a glTF file must end in .gltf or .glb")
    if len(timeline) == 0:
        raise ValueError("the timeline has no keys: nothing to export")
    if not isinstance(mesh, bool):
        raise ValueError(f"mesh must be True or False, got {mesh!r}")
    joint_names(timeline.puppet, names)  # an unknown convention, or a puppet it does not cover: before the work
    asset = gltf_asset(timeline, fps=check_fps(fps), scale=export_scale(timeline.puppet, height_m), sampling=sampling,
                       mesh=mesh, names=names)
    if suffix == ".glb":
        atomic_write_bytes(path, glb_bytes(asset))
        return [path]
    doc = json.loads(json.dumps(asset.document))
    written = []
    if embed:
        doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(asset.buffer).decode()
    else:
        bin_path = path.with_suffix(".bin")
        atomic_write_bytes(bin_path, asset.buffer)
        written.append(bin_path)
        doc["buffers"][0]["uri"] = quote(bin_path.name)
    atomic_write_text(path, json.dumps(doc, indent=1) + "\n")
    return [path] + written
