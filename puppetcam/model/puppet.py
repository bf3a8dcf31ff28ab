"""The puppet definition: a tree of joints with degrees of freedom, limits, prior sigmas and markers.

Read from a versioned TOML file (see ``calib/puppets/mannequin.toml`` and ``docs/puppet-format.md``).
A :class:`Puppet` is an immutable value; the kinematics in :mod:`puppetcam.model.kinematics` take it.
"""

from __future__ import annotations

import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..fields import FieldReader, describe
from ..fileio import read_toml
from .rotations import check_euler_sequence

FORMAT = "puppetcam.puppet"
VERSION = 1
DOF_COUNT = {"fixed": 0, "hinge": 1, "ball": 3}
_HEX = re.compile(r"#[0-9a-fA-F]{6}")
MAX_FILE_BYTES = 2**20  # the mannequin is 5 KiB
MIN_HEIGHT_M, MAX_HEIGHT_M = 0.01, 10.0  # a 1 cm figurine to a 10 m parade float
MAX_OFFSET_M = 10.0
MAX_ANGLE_DEG = 720.0  # limits and sigmas; a joint turns at most +-180 degrees about one axis, twice that unwrapped
MAX_JOINTS = 256
MAX_NAME = 200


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


def load_puppet(path: str | os.PathLike) -> Puppet:
    """Read a puppet definition file.

    Parameters
    ----------
    path : str or os.PathLike
        A puppet TOML file (docs/puppet-format.md; ``calib/puppets/mannequin.toml`` is the bundled one).

    Returns
    -------
    Puppet
        Its joints (parents first), degrees of freedom, limits, prior sigmas and markers.

    Raises
    ------
    puppetcam.FileFormatError
        The file is malformed; the message names the file and the field.

    Examples
    --------
    >>> import puppetcam
    >>> from puppetcam.model import default_puppet_path
    >>> text = open(default_puppet_path()).read().replace("height_m = 0.30", "height_m = 0.45")
    >>> open("tall.toml", "w").write(text) > 0
    True
    >>> puppet = puppetcam.load_puppet("tall.toml")
    >>> puppet.height_m, len(puppet.joints), puppet.marker_names[:3]
    (0.45, 15, ('pelvis', 'chest', 'head'))
    """
    doc = read_toml(path, what="puppet file", max_bytes=MAX_FILE_BYTES)
    return puppet_from_dict(doc, source=str(path))


def default_puppet_path():
    """The bundled 30 cm mannequin: ``calib/puppets/mannequin.toml`` of the checkout or the installed share."""
    here = Path(__file__).resolve()
    for base in (here.parents[2], Path(sys.prefix) / "share" / "puppetcam"):
        candidate = base / "calib" / "puppets" / "mannequin.toml"
        if candidate.is_file():
            return candidate
    raise FileNotFoundError("the bundled puppet calib/puppets/mannequin.toml is not installed")


def default_puppet() -> Puppet:
    """The bundled puppet: a 30 cm artist's mannequin with 16 internal degrees of freedom and 15 markers.

    Returns
    -------
    Puppet
        ``calib/puppets/mannequin.toml`` (:func:`default_puppet_path`), read by :func:`load_puppet`.

    Examples
    --------
    >>> import puppetcam
    >>> puppet = puppetcam.default_puppet()
    >>> puppet.name, puppet.height_m, puppet.joint_names[:4]
    ('mannequin-30cm', 0.3, ('pelvis', ...))
    """
    return load_puppet(default_puppet_path())


_JOINT_FIELDS = {"name", "parent", "offset_m", "dof", "axis", "euler", "limits_deg", "sigma_deg", "marker",
                 "colour_hex"}


def _joint(r, entry, n, index):
    """The n-th [[joints]] table as a Joint; ``index`` maps the names of the joints before it to their index."""
    where = f"joints[{n}]"
    r.object(entry, None, where)
    name = r.string(entry, "name", where, nonempty=True, max_len=MAX_NAME)
    where = f"joints[{n}] ({name})"
    if name in index:
        raise r.fail(f"{where}.name", "duplicate joint name")
    r.known(entry, _JOINT_FIELDS, where)
    if n == 0:
        if "parent" in entry:
            raise r.fail(f"{where}.parent", "the first joint is the root and has no parent")
        parent = -1
    else:
        parent_name = r.string(entry, "parent", where, hint=" naming a joint listed before it")
        if parent_name not in index:
            raise r.fail(f"{where}.parent", f"names no joint listed before it: {describe(parent_name)}")
        parent = index[parent_name]
    offset = r.array(entry, "offset_m", where, shape=(3,), lo=-MAX_OFFSET_M, hi=MAX_OFFSET_M, default=np.zeros(3))
    dof = r.string(entry, "dof", where, choices=tuple(DOF_COUNT), default="fixed")
    if n == 0 and dof != "fixed":
        raise r.fail(f"{where}.dof", "the root must be fixed: its 6 DOF are the view parameters")
    k = DOF_COUNT[dof]
    axis, euler, limits, sigma = np.zeros(3), "", np.zeros((k, 2)), np.zeros(k)
    if dof == "fixed":
        for key in ("axis", "limits_deg", "sigma_deg", "euler"):
            if key in entry:
                raise r.fail(f"{where}.{key}", "only hinge and ball joints take this field")
    if dof == "hinge":
        axis = r.array(entry, "axis", where, shape=(3,), lo=-1e6, hi=1e6)
        norm = float(np.linalg.norm(axis))
        if not norm > 1e-9:
            raise r.fail(f"{where}.axis", "must not be zero")
        axis = axis / norm
        limits[0] = r.array(entry, "limits_deg", where, shape=(2,), lo=-MAX_ANGLE_DEG, hi=MAX_ANGLE_DEG,
                            default=np.array([-180.0, 180.0]))
        sigma[0] = r.number(entry, "sigma_deg", where, positive=True, hi=MAX_ANGLE_DEG, default=60.0)
    elif dof == "ball":
        euler = r.string(entry, "euler", where, default="ZXY")
        with r.checking(f"{where}.euler"):
            check_euler_sequence(euler)
        limits[:] = r.array(entry, "limits_deg", where, shape=(3, 2), lo=-MAX_ANGLE_DEG, hi=MAX_ANGLE_DEG,
                            default=np.array([[-180.0, 180.0]] * 3))
        sigma[:] = r.array(entry, "sigma_deg", where, shape=(3,), lo=0, hi=MAX_ANGLE_DEG, default=np.full(3, 60.0))
        if not np.all(sigma > 0):
            raise r.fail(f"{where}.sigma_deg", f"must be positive, got {describe(sigma.tolist())}")
    if not np.all(limits[:, 0] <= limits[:, 1]):
        raise r.fail(f"{where}.limits_deg", "each range must be [min, max] with min <= max")
    colour = r.string(entry, "colour_hex", where, pattern=_HEX, hint="'#ff8000'", default="#ffffff")
    return Joint(name=name, parent=parent, offset_m=offset, dof=dof, axis=axis, euler=euler,
                 limits=np.radians(limits), sigma=np.radians(sigma),
                 marker=r.boolean(entry, "marker", where, default=False), colour_hex=colour.lower())


def puppet_from_dict(doc, *, source="<dict>"):
    """Build a :class:`Puppet` from the parsed file (a TOML document, or the copy a project embeds); every
    problem is a FileFormatError naming ``source`` and the field."""
    r = FieldReader(source)
    r.header(doc, FORMAT, VERSION)
    height = r.number(doc, "height_m", lo=MIN_HEIGHT_M, hi=MAX_HEIGHT_M)
    name = r.string(doc, "name", default=Path(source).stem, max_len=MAX_NAME)
    raw = r.list(doc, "joints", min_len=1, max_len=MAX_JOINTS)
    index, joints = {}, []
    for n, entry in enumerate(raw):
        joints.append(_joint(r, entry, n, index))
        index[joints[-1].name] = n
    if not any(j.marker for j in joints):
        raise r.fail("joints", "no joint carries a marker")
    for j in joints:
        for arr in (j.offset_m, j.axis, j.limits, j.sigma):
            arr.setflags(write=False)
    return Puppet(name=name, height_m=height, joints=tuple(joints), source=source)
