"""What a self-calibration estimates, and where each unknown sits in the shared parameter vector.

Shared unknowns (the same in every frame-set), in this order:

* one length per bone: the joint's rest offset is ``length * direction`` with the template's direction, so a bone
  grows or shrinks but keeps its rest direction; with ``symmetric`` a left bone and its right twin share one length;
* each marker's offset in its joint's frame, 3 components, or fewer on a rigid end joint (head, wrist, ankle):
  there the along-bone part of the marker and the bone's length cannot be told apart (the bone's length runs to
  the marker's level), and below a hinge (wrist, ankle) neither can the part in the bending plane and the hinge's
  zero (a straight limb is one whose end marker lines up with the hinge's centre and the bone above): only the part
  along the hinge axis is left;
* per camera its focal length (square pixels), optionally its principal point and radial k1;
* per camera after the first its pose in the rig (the first camera's frame): a rotation increment and a translation.

A bone whose joint is fixed and has no moving joint below it that is not such an end (a rigid tail) keeps the
template's length: nothing an image shows separates it from its markers' offsets.

Per frame-set unknowns: the internal pose (one column per DOF, the solver's tangent layout) and, per shot, the
root's placement in the rig frame (rotation increment, translation).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..model.puppet import Puppet

_SIDE = re.compile(r"^(l|r|left|right)_(.+)$")


def mirror_name(name):
    """The name of a joint's left/right twin ("l_elbow" <-> "r_elbow"), or None when the name has no side."""
    m = _SIDE.match(name)
    if not m:
        return None
    other = {"l": "r", "r": "l", "left": "right", "right": "left"}[m.group(1)]
    return f"{other}_{m.group(2)}"


def joint_marker_offsets(puppet: Puppet):
    """Each joint's marker offset in its own frame, (N, 3) metres: the puppet's own (format version 2) or zero."""
    return np.array([np.asarray(getattr(j, "marker_offset_m", np.zeros(3)), dtype=float) for j in puppet.joints])


@dataclass(frozen=True)
class Layout:
    """The parameter layout for one template puppet and camera count.

    parent (N,), direction (N, 3) unit rest directions (zero for the root), template_length (N,) metres;
    bone_of_joint (N,) index of each joint's length parameter, -1 when the length is held; bone_joints : per
    length parameter the joints it sets; marker_joint (M,) the joint of each marker row; marker_basis : per
    marker a (3, k) basis of its free offset components; n_cameras; principal_point, k1 : whether estimated.
    """

    puppet: Puppet
    parent: np.ndarray
    direction: np.ndarray
    template_length: np.ndarray
    bone_of_joint: np.ndarray
    bone_joints: tuple
    marker_joint: np.ndarray
    marker_basis: tuple
    n_cameras: int
    principal_point: bool
    k1: bool
    symmetric: bool

    # -- sizes and slices of the shared vector
    @property
    def n_bones(self):
        return len(self.bone_joints)

    @property
    def n_marker_params(self):
        return int(sum(b.shape[1] for b in self.marker_basis))

    @property
    def n_intrinsic_per_camera(self):
        return 1 + 2 * self.principal_point + self.k1

    @property
    def slices(self):
        nb, nm, ni, C = self.n_bones, self.n_marker_params, self.n_intrinsic_per_camera, self.n_cameras
        s0 = 0
        out = {}
        for key, size in (("bones", nb), ("markers", nm), ("intrinsics", ni * C), ("rig", 6 * (C - 1))):
            out[key] = slice(s0, s0 + size)
            s0 += size
        return out

    @property
    def n_shared(self):
        return self.slices["rig"].stop

    @property
    def marker_cols(self):
        """Per marker row, the shared columns of its offset components."""
        start = self.slices["markers"].start
        out = []
        for b in self.marker_basis:
            out.append(np.arange(start, start + b.shape[1]))
            start += b.shape[1]
        return tuple(out)

    def bone_name(self, b):
        joints = self.bone_joints[b]
        return "/".join(self.puppet.joints[j].name for j in joints)

    def shared_names(self):
        """A readable name per shared column (for reports and tests)."""
        names = [f"length {self.bone_name(b)}" for b in range(self.n_bones)]
        for m, basis in enumerate(self.marker_basis):
            name = self.puppet.joints[self.marker_joint[m]].name
            names += [f"marker {name} {'xyz'[k] if basis.shape[1] == 3 else 'ab'[k]}" for k in range(basis.shape[1])]
        for c in range(self.n_cameras):
            names.append(f"camera {c} focal")
            if self.principal_point:
                names += [f"camera {c} cx", f"camera {c} cy"]
            if self.k1:
                names.append(f"camera {c} k1")
        for c in range(1, self.n_cameras):
            names += [f"rig camera {c} {k}" for k in ("rx", "ry", "rz", "tx", "ty", "tz")]
        return names


def _moving(puppet):
    """Per joint, whether its subtree (itself included) holds a hinge or ball joint."""
    n = len(puppet.joints)
    moving = [j.dof != "fixed" for j in puppet.joints]
    for k in range(n - 1, 0, -1):
        moving[puppet.joints[k].parent] |= moving[k]
    return moving


def make_layout(puppet: Puppet, n_cameras: int, *, symmetric=False, principal_point=False, k1=False) -> Layout:
    """The layout of ``puppet``'s unknowns seen by ``n_cameras`` cameras (see the module docstring)."""
    if not (isinstance(n_cameras, int) and n_cameras >= 1):
        raise ValueError(f"n_cameras must be a positive integer, got {n_cameras!r}")
    joints = puppet.joints
    n = len(joints)
    parent = np.array([j.parent for j in joints], dtype=int)
    offsets = np.array([j.offset_m for j in joints], dtype=float)
    length = np.linalg.norm(offsets, axis=1)
    direction = np.zeros((n, 3))
    nz = length > 1e-12
    direction[nz] = offsets[nz] / length[nz, None]
    moving = _moving(puppet)
    has_children = [False] * n
    for j in joints[1:]:
        has_children[j.parent] = True
    # an end joint: fixed, no children, its own marker; its length is measured to the marker's level
    end = [i > 0 and j.dof == "fixed" and not has_children[i] and j.marker for i, j in enumerate(joints)]
    estimated = [i > 0 and nz[i] and (moving[i] or end[i]) for i in range(n)]
    bone_of_joint = np.full(n, -1, dtype=int)
    bone_joints = []
    index = {j.name: i for i, j in enumerate(joints)}
    for i in range(n):
        if not estimated[i] or bone_of_joint[i] >= 0:
            continue
        group = [i]
        twin = mirror_name(joints[i].name) if symmetric else None
        if twin is not None and twin in index and estimated[index[twin]] and bone_of_joint[index[twin]] < 0:
            group.append(index[twin])
        for k in group:
            bone_of_joint[k] = len(bone_joints)
        bone_joints.append(tuple(group))
    marker_joint = np.array(puppet.marker_joints, dtype=int)
    basis = []
    for i in marker_joint:
        if end[i] and estimated[i] and joints[joints[i].parent].dof == "hinge":
            # the part in the bending plane turns with the hinge's zero: only the part along the axis is seen
            a = np.asarray(joints[joints[i].parent].axis, dtype=float)
            a = a - direction[i] * (a @ direction[i])
            basis.append((a / np.linalg.norm(a))[:, None])
        elif end[i] and estimated[i]:
            d = direction[i]
            a = np.cross(d, [1.0, 0.0, 0.0] if abs(d[0]) < 0.9 else [0.0, 1.0, 0.0])
            a /= np.linalg.norm(a)
            basis.append(np.stack([a, np.cross(d, a)], axis=1))
        else:
            basis.append(np.eye(3))
    for arr in (parent, direction, length, bone_of_joint, marker_joint, *basis):
        arr.setflags(write=False)
    return Layout(puppet=puppet, parent=parent, direction=direction, template_length=length,
                  bone_of_joint=bone_of_joint, bone_joints=tuple(bone_joints), marker_joint=marker_joint,
                  marker_basis=tuple(basis), n_cameras=n_cameras, principal_point=bool(principal_point),
                  k1=bool(k1), symmetric=bool(symmetric))
