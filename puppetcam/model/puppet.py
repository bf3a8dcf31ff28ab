"""The puppet definition: a tree of joints with degrees of freedom, limits, prior sigmas and markers.

Read from a versioned TOML file (see ``calib/puppets/mannequin.toml`` and ``docs/puppet-format.md``).
A :class:`Puppet` is an immutable value; the kinematics in :mod:`puppetcam.model.kinematics` take it.
"""

from __future__ import annotations

import math
import re
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import FileFormatError
from .rotations import _check_sequence

FORMAT = "puppetcam.puppet"
VERSION = 1
DOF_COUNT = {"fixed": 0, "hinge": 1, "ball": 3}
_HEX = re.compile(r"^#[0-9a-fA-F]{6}$")


@dataclass(frozen=True)
class Joint:
    """One node of the puppet's tree.

    offset_m : ndarray, shape (3,)   position in the parent's frame at rest (zero for the root)
    axis : ndarray, shape (3,)       hinge axis (unit), zeros unless ``dof == "hinge"``
    limits : ndarray, shape (n, 2)   radians; n = number of DOFs (hinge: the angle; ball: the Euler angles)
    sigma : ndarray, shape (n,)      prior standard deviations, radians
    """

    name: str
    parent: int  # index of the parent joint, -1 for the root
    offset_m: np.ndarray
    dof: str
    axis: np.ndarray
    euler: str
    limits: np.ndarray
    sigma: np.ndarray
    marker: bool
    colour_hex: str

    @property
    def n_dof(self):
        return DOF_COUNT[self.dof]


@dataclass(frozen=True)
class Puppet:
    """An articulated figure. Joints are ordered parents first; joint 0 is the root."""

    name: str
    height_m: float
    joints: tuple[Joint, ...]
    source: str = ""
    _index: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        self._index.update({j.name: i for i, j in enumerate(self.joints)})

    @property
    def joint_names(self):
        return tuple(j.name for j in self.joints)

    @property
    def marker_joints(self):
        """Indices of the joints that carry a marker, in joint order: the rows of every (M, ...) array."""
        return tuple(i for i, j in enumerate(self.joints) if j.marker)

    @property
    def marker_names(self):
        return tuple(self.joints[i].name for i in self.marker_joints)

    @property
    def n_internal(self):
        """Number of internal degrees of freedom (the paper's 16 for the mannequin)."""
        return sum(j.n_dof for j in self.joints)

    def index(self, name):
        """Joint index of ``name``; ValueError naming the puppet when it has no such joint."""
        try:
            return self._index[name]
        except KeyError:
            raise ValueError(f"puppet {self.name!r} has no joint {name!r}; "
                             f"its joints are {', '.join(self.joint_names)}") from None

    def children(self, i):
        return tuple(k for k, j in enumerate(self.joints) if j.parent == i)

    def rigid_joints(self):
        """Per joint, whether its centre is fixed to the root body: bool tuple, shape (N,).

        A joint's centre moves only with the DOFs of its ancestors: a shoulder is rigid with the torso even
        though the shoulder joint itself turns.
        """
        frame_rigid = [False] * len(self.joints)  # the joint's frame moves with the root
        position_rigid = [True] * len(self.joints)
        for i, j in enumerate(self.joints):
            if j.parent >= 0:
                position_rigid[i] = frame_rigid[j.parent]
                frame_rigid[i] = frame_rigid[j.parent] and j.dof == "fixed"
            else:
                frame_rigid[i] = j.dof == "fixed"
        return tuple(position_rigid)

    def rigid_root_markers(self):
        """Marker rows (indices into ``marker_joints``) fixed to the root body (see :meth:`rigid_joints`)."""
        rigid = self.rigid_joints()
        return tuple(m for m, i in enumerate(self.marker_joints) if rigid[i])


    def core_markers(self, minimum=4):
        """Marker rows whose positions depend on the fewest DOFs, whole levels at a time until ``minimum``
        are in: the part of the figure a camera's view is estimated from. Returns (rows, rigid); rigid is True
        when no DOF lies between those markers and the root (the mannequin's seven torso markers)."""
        dofs_above = [0] * len(self.joints)
        for i, j in enumerate(self.joints):
            if j.parent >= 0:
                dofs_above[i] = dofs_above[j.parent] + self.joints[j.parent].n_dof
        depth = [dofs_above[i] for i in self.marker_joints]
        for level in sorted(set(depth)):
            rows = tuple(m for m, d in enumerate(depth) if d <= level)
            if len(rows) >= minimum:
                return rows, level == 0
        return tuple(range(len(depth))), False


def load_puppet(path):
    """Read a puppet TOML file; :class:`puppetcam.FileFormatError` names the file and field when it is bad."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except FileNotFoundError:
        raise FileFormatError(path, "", "no such puppet file") from None
    except tomllib.TOMLDecodeError as exc:
        raise FileFormatError(path, "", f"not valid TOML ({exc})") from None
    return puppet_from_dict(doc, source=str(path))


def default_puppet_path():
    """The bundled 30 cm mannequin: ``calib/puppets/mannequin.toml`` of the checkout or the installed share."""
    here = Path(__file__).resolve()
    for base in (here.parents[2], Path(sys.prefix) / "share" / "puppetcam"):
        candidate = base / "calib" / "puppets" / "mannequin.toml"
        if candidate.is_file():
            return candidate
    raise FileNotFoundError("the bundled puppet calib/puppets/mannequin.toml is not installed")


def default_puppet():
    return load_puppet(default_puppet_path())


def _vector(value, where, err, n=3):
    if not (isinstance(value, list) and len(value) == n
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)):
        raise err(where, f"must be a list of {n} finite numbers, got {value!r}")
    return np.array(value, dtype=float)


def puppet_from_dict(doc, *, source="<dict>"):
    """Build a :class:`Puppet` from the parsed file; every problem names ``source`` and the field."""

    def err(where, problem):
        return FileFormatError(source, where, problem)

    if doc.get("format") != FORMAT:
        raise err("format", f"must be {FORMAT!r}, got {doc.get('format')!r}")
    version = doc.get("version")
    if version != VERSION:
        raise err("version", f"this puppetcam reads version {VERSION}, the file has {version!r}"
                  + (" (written by a newer puppetcam: upgrade)" if isinstance(version, int) and version > VERSION else ""))
    height = doc.get("height_m")
    if not isinstance(height, (int, float)) or not height > 0:
        raise err("height_m", f"must be a positive number of metres, got {height!r}")
    raw = doc.get("joints")
    if not isinstance(raw, list) or not raw:
        raise err("joints", "must be a non-empty array of [[joints]] tables")

    index, joints = {}, []
    for n, entry in enumerate(raw):
        where = f"joints[{n}]"
        if not isinstance(entry, dict):
            raise err(where, "must be a table")
        name = entry.get("name")
        if not isinstance(name, str) or not name:
            raise err(f"{where}.name", f"must be a non-empty string, got {name!r}")
        where = f"joints[{n}] ({name})"
        if name in index:
            raise err(f"{where}.name", "duplicate joint name")
        known = {"name", "parent", "offset_m", "dof", "axis", "euler", "limits_deg", "sigma_deg", "marker", "colour_hex"}
        unknown = sorted(set(entry) - known)
        if unknown:
            raise err(f"{where}.{unknown[0]}", f"unknown field (known: {', '.join(sorted(known))})")
        parent_name = entry.get("parent")
        if n == 0:
            if parent_name is not None:
                raise err(f"{where}.parent", "the first joint is the root and has no parent")
            parent = -1
        else:
            if parent_name not in index:
                raise err(f"{where}.parent", f"names no joint listed before it: {parent_name!r}")
            parent = index[parent_name]
        offset = _vector(entry.get("offset_m", [0.0, 0.0, 0.0]), f"{where}.offset_m", err)
        dof = entry.get("dof", "fixed")
        if dof not in DOF_COUNT:
            raise err(f"{where}.dof", f"must be one of fixed, hinge, ball; got {dof!r}")
        if n == 0 and dof != "fixed":
            raise err(f"{where}.dof", "the root must be fixed: its 6 DOF are the view parameters")
        k = DOF_COUNT[dof]
        axis = np.zeros(3)
        euler = ""
        limits = np.zeros((k, 2))
        sigma = np.zeros(k)
        if dof == "hinge":
            axis = _vector(entry.get("axis"), f"{where}.axis", err)
            norm = np.linalg.norm(axis)
            if norm < 1e-9:
                raise err(f"{where}.axis", "must not be zero")
            axis = axis / norm
            lim = entry.get("limits_deg", [-180.0, 180.0])
            limits[0] = np.radians(_vector(lim, f"{where}.limits_deg", err, n=2))
            sig = entry.get("sigma_deg", 60.0)
            if not isinstance(sig, (int, float)) or not sig > 0:
                raise err(f"{where}.sigma_deg", f"must be a positive number, got {sig!r}")
            sigma[0] = math.radians(sig)
        elif dof == "ball":
            euler = entry.get("euler", "ZXY")
            try:
                _check_sequence(euler)
            except ValueError as exc:
                raise err(f"{where}.euler", str(exc)) from None
            lim = entry.get("limits_deg", [[-180.0, 180.0]] * 3)
            if not isinstance(lim, list) or len(lim) != 3:
                raise err(f"{where}.limits_deg", "a ball joint needs three [min, max] pairs")
            for a in range(3):
                limits[a] = np.radians(_vector(lim[a], f"{where}.limits_deg[{a}]", err, n=2))
            sigma[:] = np.radians(_vector(entry.get("sigma_deg", [60.0] * 3), f"{where}.sigma_deg", err))
            if not np.all(sigma > 0):
                raise err(f"{where}.sigma_deg", "must be positive")
        else:
            for key in ("axis", "limits_deg", "sigma_deg", "euler"):
                if key in entry:
                    raise err(f"{where}.{key}", "only hinge and ball joints take this field")
        for a in range(k):
            if not limits[a, 0] <= limits[a, 1]:
                raise err(f"{where}.limits_deg", "each range must be [min, max] with min <= max")
        marker = entry.get("marker", False)
        if not isinstance(marker, bool):
            raise err(f"{where}.marker", f"must be true or false, got {marker!r}")
        colour = entry.get("colour_hex", "#ffffff")
        if not isinstance(colour, str) or not _HEX.match(colour):
            raise err(f"{where}.colour_hex", f"must look like '#ff8000', got {colour!r}")
        index[name] = n
        joints.append(Joint(name=name, parent=parent, offset_m=offset, dof=dof, axis=axis, euler=euler,
                            limits=limits, sigma=sigma, marker=marker, colour_hex=colour.lower()))
    if not any(j.marker for j in joints):
        raise err("joints", "no joint carries a marker")
    for j in joints:
        for arr in (j.offset_m, j.axis, j.limits, j.sigma):
            arr.setflags(write=False)
    name = doc.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise err("name", f"must be a string, got {name!r}")
    return Puppet(name=name, height_m=float(height), joints=tuple(joints), source=source)
