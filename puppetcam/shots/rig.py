"""A locked rig among the shots' cameras: shots taken at one moment by rig cameras share one pose block.

Cameras fixed to each other (a calibrated rig, :mod:`puppetcam.calibration.rig_file`) that fire together see
the figure from known relative poses, so their shots of one moment need 6 unknowns between them, not 6 each:
the root's pose in the rig frame, each camera's view following through its fixed ``R_cam_from_rig``,
``t_cam_from_rig`` (the multi-camera solver's locked-rig mode, :func:`puppetcam.solve.solve` with ``rig``).
Every other shot (a moved camera, a camera outside the rig, a rig camera alone at its moment) keeps a free
view. :func:`shot_blocks` works out which shot goes in which block; ``solve_shots(..., rig=...)`` uses it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.views import Rig
from .shotset import ShotSet


@dataclass(frozen=True)
class ShotRig:
    """The cameras of a locked rig by id.

    camera_ids : tuple of C distinct camera ids, in the order of ``rig``'s cameras
    rig : the :class:`~puppetcam.solve.Rig` (``X_cam = R_cam_from_rig[c] @ X_rig + t_cam_from_rig[c]``)
    """

    camera_ids: tuple
    rig: Rig

    def __post_init__(self):
        ids = tuple(self.camera_ids)
        if not all(isinstance(c, str) and c for c in ids):
            raise ValueError(f"camera_ids must be non-empty strings, got {ids!r:.120}")
        if len(set(ids)) != len(ids):
            raise ValueError(f"camera_ids must be distinct, got {ids!r:.120}")
        if not isinstance(self.rig, Rig):
            raise ValueError(f"rig must be a Rig, got {type(self.rig).__name__}")
        if self.rig.n_cameras != len(ids):
            raise ValueError(f"the rig has {self.rig.n_cameras} camera(s) but {len(ids)} camera id(s) were given")
        object.__setattr__(self, "camera_ids", ids)

    @classmethod
    def from_cameras(cls, cameras) -> "ShotRig":
        """The rig of the cameras that have a pose in it: anything with ``camera_id``, ``R_cam_from_rig`` and
        ``t_cam_from_rig`` (a project's :class:`~puppetcam.project.CameraEntry`, a rig file's ``RigCamera``);
        cameras whose pose is None are left out. ValueError when fewer than two remain (no rig to lock)."""
        placed = [c for c in cameras if getattr(c, "R_cam_from_rig", None) is not None]
        if len(placed) < 2:
            raise ValueError(f"a locked rig needs at least two cameras with a pose in the rig, got {len(placed)}")
        return cls(tuple(c.camera_id for c in placed),
                   Rig(np.stack([c.R_cam_from_rig for c in placed]), np.stack([c.t_cam_from_rig for c in placed])))

    def index(self, camera_id):
        """The camera's row in ``rig``, or None when it is not in the rig."""
        try:
            return self.camera_ids.index(camera_id)
        except ValueError:
            return None


@dataclass(frozen=True)
class ShotBlocks:
    """Which pose block each shot's view goes through.

    cam_block : (S,) int, the block of each shot
    R_cam_from_block, t_cam_from_block : (S, 3, 3), (S, 3): the fixed transform from the block's frame to the
        shot's camera (the rig pose for a locked shot, identity for a free view)
    units : per block, the tuple of its shots (0-based, in shot order); blocks are ordered by their first shot
    locked : per block, True when its shots are rig cameras of one moment (two or more)
    """

    cam_block: np.ndarray
    R_cam_from_block: np.ndarray
    t_cam_from_block: np.ndarray
    units: tuple
    locked: tuple

    @property
    def any_locked(self):
        return any(self.locked)

    @property
    def n_blocks(self):
        return len(self.units)

    def unit_of(self, s):
        return int(self.cam_block[s])


def shot_blocks(shot_set: ShotSet, rig: ShotRig | None = None) -> ShotBlocks:
    """Group the shots into pose blocks: the shots of one ``moment`` taken by two or more cameras of ``rig``
    share a block, every other shot has a free view of its own (all free when ``rig`` is None)."""
    if rig is not None and not isinstance(rig, ShotRig):
        raise ValueError(f"rig must be a ShotRig or None, got {type(rig).__name__}")
    S = len(shot_set)
    groups = {}
    key_of = []
    for s, shot in enumerate(shot_set):
        in_rig = rig is not None and shot.moment is not None and rig.index(shot.camera_id) is not None
        key = ("moment", shot.moment) if in_rig else ("alone", s)
        key_of.append(key)
        groups.setdefault(key, []).append(s)
    # a rig camera alone at its moment is a free view: nothing else fixes its place
    units = []
    for key, members in groups.items():
        if key[0] == "moment" and len(members) < 2:
            key_of[members[0]] = ("alone", members[0])
    order = {}
    for s, key in enumerate(key_of):
        order.setdefault(key, len(order))
        if order[key] == len(units):
            units.append([])
        units[order[key]].append(s)
    cam_block = np.array([order[k] for k in key_of], dtype=int)
    R = np.tile(np.eye(3), (S, 1, 1))
    t = np.zeros((S, 3))
    locked = []
    for members in units:
        lock = len(members) > 1
        locked.append(lock)
        if lock:
            for s in members:
                c = rig.index(shot_set[s].camera_id)
                R[s], t[s] = rig.rig.R_cam_from_rig[c], rig.rig.t_cam_from_rig[c]
    return ShotBlocks(cam_block, R, t, tuple(tuple(u) for u in units), tuple(locked))
