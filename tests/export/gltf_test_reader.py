"""A tiny glTF 2.0 reader for the tests: accessors, node hierarchy and the animation, evaluated the way the glTF
specification says (STEP holds, LINEAR slerps rotations and lerps translations)."""

import base64
import json
import struct
from pathlib import Path

import numpy as np

from puppetcam.model.batch_rotations import matrices_from_quaternions, quaternion_slerp_batch


def read(path):
    path = Path(path)
    data = path.read_bytes()
    if path.suffix == ".glb":
        magic, version, length = struct.unpack_from("<III", data, 0)
        assert magic == 0x46546C67 and version == 2 and length == len(data)
        n_json, kind = struct.unpack_from("<II", data, 12)
        assert kind == 0x4E4F534A
        doc = json.loads(data[20:20 + n_json])
        n_bin, kind = struct.unpack_from("<II", data, 20 + n_json)
        assert kind == 0x004E4942
        buffer = data[28 + n_json:28 + n_json + n_bin]
    else:
        doc = json.loads(data)
        uri = doc["buffers"][0]["uri"]
        if uri.startswith("data:"):
            buffer = base64.b64decode(uri.split(",", 1)[1])
        else:
            buffer = (path.parent / uri).read_bytes()
    assert len(buffer) >= doc["buffers"][0]["byteLength"]
    return doc, buffer


def accessor(doc, buffer, index):
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[acc["type"]]
    dtype = {5126: "<f4", 5121: "u1", 5123: "<u2", 5125: "<u4"}[acc["componentType"]]
    start = view["byteOffset"] + acc.get("byteOffset", 0)
    a = np.frombuffer(buffer, dtype=dtype, count=acc["count"] * width, offset=start)
    a = a.astype(float) if acc["componentType"] == 5126 else a.astype(int)
    if acc["type"] == "MAT4":  # column major
        return a.reshape(acc["count"], 4, 4).transpose(0, 2, 1)
    return a.reshape(acc["count"], width) if width > 1 else a


def _sample(times, values, interpolation, t, rotation):
    k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1)
    if interpolation == "STEP" or len(times) == 1:
        return values[k]
    k = np.minimum(k, len(times) - 2)
    u = np.clip((t - times[k]) / (times[k + 1] - times[k]), 0.0, 1.0)
    a, b = values[k], values[k + 1]
    if rotation:  # glTF stores x, y, z, w
        wa, wb = a[:, [3, 0, 1, 2]], b[:, [3, 0, 1, 2]]
        return quaternion_slerp_batch(wa, wb, u)[:, [1, 2, 3, 0]]
    return a + u[:, None] * (b - a)


def node_world_matrices(doc):
    """(nodes, 4, 4) world matrices of the nodes' own transforms (no animation)."""
    n = len(doc["nodes"])
    local = np.tile(np.eye(4), (n, 1, 1))
    for i, node in enumerate(doc["nodes"]):
        q = np.array(node.get("rotation", [0, 0, 0, 1]), float)
        local[i, :3, :3] = matrices_from_quaternions(q[None, [3, 0, 1, 2]])[0]
        local[i, :3, 3] = node.get("translation", [0, 0, 0])
    parent = {c: p for p, node in enumerate(doc["nodes"]) for c in node.get("children", [])}
    world = np.empty_like(local)
    for i in range(n):  # parents are listed first by puppetcam
        world[i] = world[parent[i]] @ local[i] if i in parent else local[i]
    return world


def node_world_positions(doc, buffer, t):
    """World positions (F, nodes, 3) of every node at times ``t`` (F,)."""
    n = len(doc["nodes"])
    F = len(t)
    T = np.array([node.get("translation", [0, 0, 0]) for node in doc["nodes"]], float)[None].repeat(F, 0)
    Q = np.array([node.get("rotation", [0, 0, 0, 1]) for node in doc["nodes"]], float)[None].repeat(F, 0)
    anim = doc["animations"][0]
    for ch in anim["channels"]:
        s = anim["samplers"][ch["sampler"]]
        times = accessor(doc, buffer, s["input"])
        values = accessor(doc, buffer, s["output"])
        node, kind = ch["target"]["node"], ch["target"]["path"]
        v = _sample(times, values, s["interpolation"], t, kind == "rotation")
        (Q if kind == "rotation" else T)[:, node] = v
    parent = {c: p for p, node in enumerate(doc["nodes"]) for c in node.get("children", [])}
    R = matrices_from_quaternions(Q[..., [3, 0, 1, 2]])
    R_world = np.empty_like(R)
    p_world = np.empty((F, n, 3))
    for i in range(n):  # parents are listed first by puppetcam
        if i in parent:
            p = parent[i]
            R_world[:, i] = R_world[:, p] @ R[:, i]
            p_world[:, i] = p_world[:, p] + np.einsum("fij,fj->fi", R_world[:, p], T[:, i])
        else:
            R_world[:, i], p_world[:, i] = R[:, i], T[:, i]
    return p_world
