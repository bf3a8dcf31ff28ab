"""The shot set value: several frames of one held pose, from any mix of cameras and moments.

A puppet holds its pose as long as the animator likes, so one camera moved between shots (or the puppet turned
on a turntable) gives as many views as wanted. Each :class:`Shot` is one camera's marker points of one frame, that
camera's id and intrinsics, and where the frame came from (:class:`FrameSource`: a file and frame index, or for a
live camera the encoded image itself, under a size bound), so the shots can be detected again later.

Only values here (no solving, no images decoded): the app, the project file and the solver all share them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.camera import Intrinsics

MAX_SHOTS = 16
MAX_IMAGE_BYTES = 2 * 2**20  # an encoded 640x480 PNG is about 0.5 MB; 1080p about 2 MB
MAX_FRAME_INDEX = 2**53
MAX_PATH = 4096
MAX_POINT_PX = 1e6
IMAGE_SIGNATURES = {"png": b"\x89PNG\r\n\x1a\n", "jpeg": b"\xff\xd8\xff"}


@dataclass(frozen=True)
class FrameSource:
    """Where a shot's frame came from.

    path : the video, image file or image-sequence pattern the frame was read from ("" for a live camera)
    frame : the frame's index in that source (0 for a single image)
    image : for a live camera, the frame itself encoded as PNG or JPEG, at most MAX_IMAGE_BYTES (None otherwise)
    """

    path: str = ""
    frame: int = 0
    image: bytes | None = None

    def __post_init__(self):
        if not isinstance(self.path, str) or len(self.path) > MAX_PATH:
            raise ValueError(f"path must be a string of at most {MAX_PATH} characters, got {self.path!r:.80}")
        f = self.frame
        if isinstance(f, bool) or not isinstance(f, (int, np.integer)) or not 0 <= f <= MAX_FRAME_INDEX:
            raise ValueError(f"frame must be an integer index >= 0, got {f!r}")
        object.__setattr__(self, "frame", int(f))
        if self.image is not None:
            if not isinstance(self.image, (bytes, bytearray, memoryview)):
                raise ValueError(f"image must be encoded bytes (PNG or JPEG) or None, got {type(self.image).__name__}")
            data = bytes(self.image)
            if len(data) > MAX_IMAGE_BYTES:
                raise ValueError(f"image holds {len(data)} bytes, more than the {MAX_IMAGE_BYTES} a shot may keep; "
                                 "store a smaller or JPEG-encoded frame")
            if image_format(data) is None:
                raise ValueError("image must be a PNG or JPEG file's bytes (its signature is neither)")
            object.__setattr__(self, "image", data)
        if (self.path == "") == (self.image is None):
            raise ValueError("a frame source is either a file (path and frame) or a live camera's image, "
                             f"not {'both' if self.path else 'neither'}")

    @property
    def live(self):
        return self.image is not None

    def describe(self):
        return "a live image" if self.live else f"frame {self.frame} of {self.path}"


def image_format(data: bytes):
    """"png", "jpeg" or None from the bytes' signature."""
    for name, sig in IMAGE_SIGNATURES.items():
        if data[:len(sig)] == sig:
            return name
    return None


@dataclass(frozen=True, eq=False)
class Shot:
    """One camera's view of the held pose.

    points_px : ndarray, shape (M, 2), pixels in the puppet's ``marker_names`` order, NaN where missing
    camera_id : the camera that took it (shots of one camera share its intrinsics)
    intrinsics : that camera's :class:`~puppetcam.model.Intrinsics`
    source : where the frame came from (None: not kept, the shot cannot be detected again)
    moment : a label shared by shots taken at the same instant (a rig's cameras firing together), or None; with
        a locked rig (:class:`~puppetcam.shots.ShotRig`) such shots share one pose block, the rig's relative
        poses fixed, instead of a free view each
    """

    points_px: np.ndarray
    camera_id: str
    intrinsics: Intrinsics
    source: FrameSource | None = None
    moment: str | None = None

    def __post_init__(self):
        pts = np.array(self.points_px, dtype=float)
        if pts.ndim != 2 or pts.shape[1:] != (2,) or pts.shape[0] < 1:
            raise ValueError(f"points_px must have shape (M, 2), got {np.shape(self.points_px)}")
        if np.isinf(pts).any() or (np.nan_to_num(np.abs(pts)) > MAX_POINT_PX).any():
            raise ValueError(f"points_px must be finite pixels within {MAX_POINT_PX:g} of the image, or NaN where a "
                             "marker is missing")
        # a marker is there or not: half a point is a bug upstream
        pts[np.isnan(pts).any(axis=1)] = np.nan
        pts.setflags(write=False)
        object.__setattr__(self, "points_px", pts)
        if not isinstance(self.camera_id, str) or not self.camera_id or len(self.camera_id) > 200:
            raise ValueError(f"camera_id must be a non-empty string (at most 200 characters), got {self.camera_id!r}")
        if not isinstance(self.intrinsics, Intrinsics):
            raise ValueError(f"intrinsics must be an Intrinsics, got {type(self.intrinsics).__name__}")
        if self.source is not None and not isinstance(self.source, FrameSource):
            raise ValueError(f"source must be a FrameSource or None, got {type(self.source).__name__}")
        if self.moment is not None and (not isinstance(self.moment, str) or not self.moment
                                        or len(self.moment) > 200):
            raise ValueError(f"moment must be None or a non-empty string (at most 200 characters), got "
                             f"{self.moment!r:.80}")

    @property
    def n_found(self):
        return int(np.isfinite(self.points_px[:, 0]).sum())

    def replace(self, **changes):
        fields = {name: getattr(self, name) for name in self.__dataclass_fields__}
        fields.update(changes)
        return Shot(**fields)

    def __eq__(self, other):
        if not isinstance(other, Shot):
            return NotImplemented
        a, b = self.intrinsics, other.intrinsics
        return (self.camera_id == other.camera_id and self.source == other.source and self.moment == other.moment
                and np.array_equal(self.points_px, other.points_px, equal_nan=True)
                and np.array_equal(a.K, b.K) and np.array_equal(a.dist, b.dist)
                and (a.width, a.height, a.calibrated) == (b.width, b.height, b.calibrated))

    __hash__ = None


@dataclass(frozen=True, eq=False)
class ShotSet:
    """Several shots of one held pose, solved together by :func:`puppetcam.shots.solve_shots`.

    shots : tuple of 1..MAX_SHOTS :class:`Shot`, in the order they were taken (messages count them from 1)
    Checked when made (ValueError naming the shot and field): every shot has the same number of markers (one
    puppet), sees at least one, and one camera id keeps one image size; one camera takes at most one shot per
    moment; live images at most MAX_IMAGE_BYTES each.
    """

    shots: tuple

    def __post_init__(self):
        shots = tuple(self.shots)
        if not 1 <= len(shots) <= MAX_SHOTS:
            raise ValueError(f"a shot set holds 1 to {MAX_SHOTS} shots, got {len(shots)}")
        for n, s in enumerate(shots):
            if not isinstance(s, Shot):
                raise ValueError(f"shot {n + 1}: must be a Shot, got {type(s).__name__}")
        M = shots[0].points_px.shape[0]
        sizes = {}
        taken = {}
        for n, s in enumerate(shots):
            if s.points_px.shape[0] != M:
                raise ValueError(f"shot {n + 1}: points_px has {s.points_px.shape[0]} markers but shot 1 has {M}: "
                                 "the shots are of different puppets")
            if s.n_found == 0:
                raise ValueError(f"shot {n + 1}: points_px has no marker (all NaN): nothing to solve from")
            size = (s.intrinsics.width, s.intrinsics.height)
            first = sizes.setdefault(s.camera_id, (n, size))
            if first[1] != size:
                raise ValueError(f"shot {n + 1}: intrinsics of camera {s.camera_id!r} are for a {size[0]}x{size[1]} "
                                 f"image but shot {first[0] + 1} of that camera is {first[1][0]}x{first[1][1]}")
            if s.moment is not None:
                before = taken.setdefault((s.camera_id, s.moment), n)
                if before != n:
                    raise ValueError(f"shot {n + 1}: camera {s.camera_id!r} already took shot {before + 1} at moment "
                                     f"{s.moment!r}: a camera takes one frame at a time (give the shots other moments)")
        object.__setattr__(self, "shots", shots)

    def __len__(self):
        return len(self.shots)

    def __iter__(self):
        return iter(self.shots)

    def __getitem__(self, i):
        return self.shots[i]

    @property
    def n_markers(self):
        return self.shots[0].points_px.shape[0]

    @property
    def points_px(self):
        """ndarray, shape (S, M, 2): every shot's points, as the solver takes them (one 'camera' per shot)."""
        return np.stack([s.points_px for s in self.shots])

    @property
    def cameras(self):
        """Tuple of S Intrinsics, one per shot."""
        return tuple(s.intrinsics for s in self.shots)

    @property
    def camera_ids(self):
        return tuple(s.camera_id for s in self.shots)

    @property
    def moments(self):
        return tuple(s.moment for s in self.shots)

    def adding(self, shot: Shot) -> "ShotSet":
        """A new set with ``shot`` appended (checked like a new set)."""
        return ShotSet(self.shots + (shot,))

    def without(self, index) -> "ShotSet":
        """A new set without shot ``index`` (0-based); ValueError when it is the last one."""
        if not 0 <= index < len(self.shots):
            raise ValueError(f"index must be a shot index in [0, {len(self.shots)}), got {index}")
        return ShotSet(self.shots[:index] + self.shots[index + 1:])

    def __eq__(self, other):
        if not isinstance(other, ShotSet):
            return NotImplemented
        return len(self.shots) == len(other.shots) and all(a == b for a, b in zip(self.shots, other.shots))

    __hash__ = None


def check_puppet(shot_set: ShotSet, puppet) -> None:
    """ValueError when the shots' marker rows are not the puppet's (another puppet's shots)."""
    M = len(puppet.marker_joints)
    if shot_set.n_markers != M:
        raise ValueError(f"the shots have {shot_set.n_markers} markers but puppet {puppet.name!r} has {M} "
                         f"({', '.join(puppet.marker_names)}): shots of another puppet")

