"""The puppet definition: a tree of joints with degrees of freedom, limits, prior sigmas and markers.

Read from a versioned TOML file (see ``calib/puppets/mannequin.toml`` and ``docs/puppet-format.md``); version 2
adds each marker's offset from its joint's centre and its physical radius, version 1 files still read (markers at
the centres, radius :data:`DEFAULT_MARKER_RADIUS_M`). :mod:`puppetcam.model.puppet_writer` writes version 2.
A :class:`Puppet` is an immutable value; the kinematics in :mod:`puppetcam.model.kinematics` take it, and its
``with_...`` methods give a changed copy (bone offsets, marker offsets, marker radii), checked like the file.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from dataclasses import replace as _replace
from pathlib import Path

import numpy as np

from ..fields import FieldReader, describe
from ..fileio import read_toml
from .rotations import check_euler_sequence

FORMAT = "puppetcam.puppet"
VERSION = 2  # written; 1 and 2 are read
READS = (1, 2)
DEFAULT_MARKER_RADIUS_M = 0.008  # what the renderer and detector assumed before version 2: 8 mm on the 30 cm figure
MAX_MARKER_OFFSET = 0.5  # a marker's offset from its joint, at most half the figure's height
MAX_MARKER_RADIUS = 0.25  # a marker's radius, at most a quarter of the figure's height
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
    marker_offset_m : ndarray, shape (3,)  the marker's centre in this joint's own (rotated) frame; zeros: the
                                     joint's centre (always zeros without a marker)
    marker_radius_m : float          the marker's physical radius, metres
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
    marker_offset_m: np.ndarray = field(default_factory=lambda: _frozen(np.zeros(3)))
    marker_radius_m: float = DEFAULT_MARKER_RADIUS_M

    @property
    def n_dof(self):
        return DOF_COUNT[self.dof]


def _frozen(a):
    a.setflags(write=False)
    return a


def marker_problem(offset, radius, height_m):
    """What is wrong with a marker's offset (3,) and radius for a figure ``height_m`` tall: (field, problem), or
    None when both are fine."""
    offset = np.asarray(offset, dtype=float)
    if offset.shape != (3,) or not np.all(np.isfinite(offset)):
        return "marker_offset_m", f"must be three finite numbers [x, y, z] in metres, got {describe(offset.tolist())}"
    distance = float(np.linalg.norm(offset))
    if not distance <= MAX_MARKER_OFFSET * height_m:
        return "marker_offset_m", (f"{describe(offset.tolist())} is {distance:.3g} m from the joint's centre, more "
                                   f"than half the figure's height ({height_m:g} m): give metres in the joint's frame")
    if isinstance(radius, bool) or not isinstance(radius, (int, float, np.floating, np.integer)):
        return "marker_radius_m", f"must be a number, got {describe(radius)}"
    if not 0.0 < float(radius) <= MAX_MARKER_RADIUS * height_m:
        return "marker_radius_m", (f"must be positive and at most a quarter of the figure's height "
                                   f"({MAX_MARKER_RADIUS * height_m:g} m), got {describe(radius)}")
    return None


def check_marker(offset, radius, height_m, where="marker"):
    """A marker's offset and radius checked by :func:`marker_problem`; ValueError ``"<where>.<field>: ..."``.
    Returns (offset as a read-only float array, shape (3,), radius as a float)."""
    problem = marker_problem(offset, radius, height_m)
    if problem is not None:
        raise ValueError(f"{where}.{problem[0]}: {problem[1]}")
    return _frozen(np.array(offset, dtype=float)), float(radius)


@dataclass(frozen=True)
class Puppet:
    """An articulated figure. Joints are ordered parents first; joint 0 is the root."""

    name: str
    height_m: float
    joints: tuple[Joint, ...]
    source: str = ""
    _index: dict = field(default_factory=dict, repr=False, compare=False)
    marker_radius_m: float = DEFAULT_MARKER_RADIUS_M  # the file-level default of the joints' marker_radius_m

    def __post_init__(self):
        # a fresh index: dataclasses.replace passes the old one along
        object.__setattr__(self, "_index", {j.name: i for i, j in enumerate(self.joints)})

    @property
    def marker_offsets_m(self):
        """Each marker's offset in its joint's frame: ndarray, shape (M, 3), rows in ``marker_names`` order."""
        return np.array([self.joints[i].marker_offset_m for i in self.marker_joints], dtype=float).reshape(-1, 3)

    @property
    def marker_radii_m(self):
        """Each marker's physical radius: ndarray, shape (M,), rows in ``marker_names`` order."""
        return np.array([self.joints[i].marker_radius_m for i in self.marker_joints], dtype=float)

    @property
    def bone_offsets_m(self):
        """Each joint's offset in its parent's frame: ndarray, shape (N, 3) (row 0, the root, is zero)."""
        return np.array([j.offset_m for j in self.joints], dtype=float)

    def _rows(self, values, names, what):
        """{index into names: value} from a mapping by name or a sequence with one row per name."""
        if isinstance(values, Mapping):
            out = {}
            for key, v in values.items():
                if key not in names:
                    raise ValueError(f"{what}: puppet {self.name!r} has no {key!r} among {', '.join(names)}")
                out[names.index(key)] = v
            return out
        values = list(values)
        if len(values) != len(names):
            raise ValueError(f"{what}: expected {len(names)} rows ({', '.join(names)}), got {len(values)}")
        return dict(enumerate(values))

    def _with_joints(self, changes, **puppet_changes):
        joints = list(self.joints)
        for i, kw in changes.items():
            joints[i] = _replace(joints[i], **kw)
        return Puppet(name=puppet_changes.get("name", self.name), height_m=puppet_changes.get("height_m", self.height_m),
                      joints=tuple(joints), source="", marker_radius_m=self.marker_radius_m)

    def with_bone_offsets(self, offsets_m):
        """A copy with other bone offsets (each joint's position in its parent's frame at rest).

        offsets_m : mapping {joint name: (3,)} or array-like, shape (N, 3) in joint order (the root's row is
        ignored: it has no parent). Every offset must be finite and within 10 m (ValueError naming the joint).
        """
        changes = {}
        for i, v in self._rows(offsets_m, self.joint_names, "offset_m").items():
            if i == 0:
                continue
            v = np.array(v, dtype=float)
            if v.shape != (3,) or not np.all(np.isfinite(v)) or np.abs(v).max() > MAX_OFFSET_M:
                raise ValueError(f"joints[{i}] ({self.joints[i].name}).offset_m: must be three finite numbers within "
                                 f"{MAX_OFFSET_M:g} m, got {describe(v.tolist())}")
            changes[i] = {"offset_m": _frozen(v)}
        return self._with_joints(changes)

    def with_marker_offsets(self, offsets_m):
        """A copy with other marker offsets (each marker's centre in its joint's own frame).

        offsets_m : mapping {marker (joint) name: (3,)} or array-like, shape (M, 3) in ``marker_names`` order.
        Checked like the file (:func:`check_marker`): at most half the height from the joint.
        """
        changes = {}
        for m, v in self._rows(offsets_m, self.marker_names, "marker_offset_m").items():
            i = self.marker_joints[m]
            offset, _ = check_marker(v, self.joints[i].marker_radius_m, self.height_m,
                                     f"joints[{i}] ({self.joints[i].name})")
            changes[i] = {"marker_offset_m": offset}
        return self._with_joints(changes)

    def with_marker_radii(self, radii_m):
        """A copy with other marker radii: mapping {marker name: metres} or array-like, shape (M,)."""
        changes = {}
        for m, v in self._rows(radii_m, self.marker_names, "marker_radius_m").items():
            i = self.marker_joints[m]
            _, radius = check_marker(self.joints[i].marker_offset_m, v, self.height_m,
                                     f"joints[{i}] ({self.joints[i].name})")
            changes[i] = {"marker_radius_m": radius}
        return self._with_joints(changes)

    def scaled(self, factor, *, name=None):
        """A copy ``factor`` times the size: bone offsets, marker offsets, marker radii and height all scale."""
        factor = float(factor)
        if not (np.isfinite(factor) and factor > 0) or not MIN_HEIGHT_M <= factor * self.height_m <= MAX_HEIGHT_M:
            raise ValueError(f"factor: must be positive and give a height in [{MIN_HEIGHT_M}, {MAX_HEIGHT_M}] m, "
                             f"got {factor!r}")
        changes = {i: {"offset_m": _frozen(j.offset_m * factor), "marker_offset_m": _frozen(j.marker_offset_m * factor),
                       "marker_radius_m": j.marker_radius_m * factor} for i, j in enumerate(self.joints)}
        out = self._with_joints(changes, height_m=self.height_m * factor, name=name or self.name)
        object.__setattr__(out, "marker_radius_m", self.marker_radius_m * factor)
        return out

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

    def off_centre_markers(self):
        """Per marker row, whether its offset is not zero: bool tuple, shape (M,). A marker at its joint's centre
        moves with the joint's ancestors only, one off the centre also with the joint's own DOFs."""
        return tuple(bool(np.any(self.joints[i].marker_offset_m != 0)) for i in self.marker_joints)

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
        """Marker rows (indices into ``marker_joints``) fixed to the root body (see :meth:`rigid_joints`); a
        marker off its joint's centre is fixed to the root only when the joint's own frame is."""
        rigid = self.rigid_joints()
        off = self.off_centre_markers()
        return tuple(m for m, i in enumerate(self.marker_joints)
                     if rigid[i] and (not off[m] or self._frame_rigid(i)))

    def _frame_rigid(self, i):
        while i >= 0:
            if self.joints[i].dof != "fixed":
                return False
            i = self.joints[i].parent
        return True


    def core_markers(self, minimum=4):
        """Marker rows whose positions depend on the fewest DOFs, whole levels at a time until ``minimum``
        are in: the part of the figure a camera's view is estimated from. Returns (rows, rigid); rigid is True
        when no DOF lies between those markers and the root (the mannequin's seven torso markers)."""
        dofs_above = [0] * len(self.joints)
        for i, j in enumerate(self.joints):
            if j.parent >= 0:
                dofs_above[i] = dofs_above[j.parent] + self.joints[j.parent].n_dof
        off = self.off_centre_markers()
        depth = [dofs_above[i] + (self.joints[i].n_dof if off[m] else 0) for m, i in enumerate(self.marker_joints)]
        for level in sorted(set(depth)):
            rows = tuple(m for m, d in enumerate(depth) if d <= level)
            if len(rows) >= minimum:
                return rows, level == 0
        return tuple(range(len(depth))), False


def same_puppet(a: Puppet, b: Puppet) -> bool:
    """Whether two puppets describe the same figure, bit for bit (every field but ``source``)."""
    if (a.name, a.height_m, a.marker_radius_m, len(a.joints)) != (b.name, b.height_m, b.marker_radius_m,
                                                                    len(b.joints)):
        return False
    for ja, jb in zip(a.joints, b.joints):
        if (ja.name, ja.parent, ja.dof, ja.euler, ja.marker, ja.colour_hex, ja.marker_radius_m) != \
                (jb.name, jb.parent, jb.dof, jb.euler, jb.marker, jb.colour_hex, jb.marker_radius_m):
            return False
        if not all(np.array_equal(x, y) for x, y in ((ja.offset_m, jb.offset_m), (ja.axis, jb.axis),
                                                      (ja.limits, jb.limits), (ja.sigma, jb.sigma),
                                                      (ja.marker_offset_m, jb.marker_offset_m))):
            return False
    return True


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
                 "colour_hex", "marker_offset_m", "marker_radius_m"}
_V2_FIELDS = ("marker_offset_m", "marker_radius_m")


def _joint(r, entry, n, index, *, version=VERSION, height_m=1.0, default_radius=DEFAULT_MARKER_RADIUS_M):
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
        if abs(norm - 1.0) > 1e-12:  # a unit axis is taken as written, so that a saved puppet reads back exactly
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
    marker = r.boolean(entry, "marker", where, default=False)
    for key in _V2_FIELDS:
        if key in entry and version < 2:
            raise r.fail(f"{where}.{key}", "a version 2 field: set version = 2 at the top of the file")
        if key in entry and not marker:
            raise r.fail(f"{where}.{key}", "only a joint with marker = true takes this field")
    marker_offset = r.array(entry, "marker_offset_m", where, shape=(3,), lo=-MAX_OFFSET_M, hi=MAX_OFFSET_M,
                            default=np.zeros(3))
    radius = r.number(entry, "marker_radius_m", where, default=default_radius)
    problem = marker_problem(marker_offset, radius, height_m)
    if problem is not None:
        raise r.fail(f"{where}.{problem[0]}", problem[1])
    marker_offset = _frozen(marker_offset)
    return Joint(name=name, parent=parent, offset_m=offset, dof=dof, axis=axis, euler=euler,
                 limits=np.radians(limits), sigma=np.radians(sigma), marker=marker, colour_hex=colour.lower(),
                 marker_offset_m=marker_offset, marker_radius_m=radius)


def puppet_from_dict(doc, *, source="<dict>"):
    """Build a :class:`Puppet` from the parsed file (a TOML document, or the copy a project embeds); every
    problem is a FileFormatError naming ``source`` and the field."""
    r = FieldReader(source)
    version = r.header(doc, FORMAT, READS)
    r.known(doc, _FILE_FIELDS if version >= 2 else _FILE_FIELDS - {"marker_radius_m"})
    height = r.number(doc, "height_m", lo=MIN_HEIGHT_M, hi=MAX_HEIGHT_M)
    name = r.string(doc, "name", default=Path(source).stem, max_len=MAX_NAME)
    default_radius = r.number(doc, "marker_radius_m", positive=True, hi=MAX_MARKER_RADIUS * height,
                              default=DEFAULT_MARKER_RADIUS_M)
    raw = r.list(doc, "joints", min_len=1, max_len=MAX_JOINTS)
    index, joints = {}, []
    for n, entry in enumerate(raw):
        joints.append(_joint(r, entry, n, index, version=version, height_m=height, default_radius=default_radius))
        index[joints[-1].name] = n
    if not any(j.marker for j in joints):
        raise r.fail("joints", "no joint carries a marker")
    for j in joints:
        for arr in (j.offset_m, j.axis, j.limits, j.sigma):
            arr.setflags(write=False)
    return Puppet(name=name, height_m=height, joints=tuple(joints), source=source, marker_radius_m=default_radius)


_FILE_FIELDS = {"format", "version", "name", "height_m", "marker_radius_m", "joints"}
