"""Calibration boards: a ChArUco board (recommended: partly hidden views still count, and every corner has an
identity, which the rig calibration needs) or a plain chessboard; their 3D corner positions, a printable PNG
at true size, and a small JSON description to calibrate with the same board later.

Board frame: origin at the top-left corner of the squared area as printed, x to the right along the squares,
y down, z into the board; metres.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from ..fields import FieldReader
from ..fileio import atomic_write_bytes, atomic_write_json, read_versioned_json

BOARD_FORMAT = "puppetcam.board"
BOARD_VERSION = 1
KINDS = ("charuco", "chessboard")
MM_PER_INCH = 25.4
MAX_FILE_BYTES = 2**20  # a board description is a few hundred bytes


def aruco_dictionary_names():
    return sorted(name for name in dir(cv2.aruco) if name.startswith("DICT_") and name.upper() == name)


@dataclass(frozen=True)
class BoardSpec:
    """A calibration board.

    kind : ``"charuco"`` or ``"chessboard"``.
    squares_x, squares_y : number of squares across and down (a chessboard's inner corners are one fewer).
    square_m : side of a square in metres as printed (measure the print: printers scale).
    marker_m : side of an ArUco marker inside a white square (ChArUco only).
    dictionary : ArUco dictionary name (ChArUco only), e.g. ``"DICT_5X5_100"``.
    legacy : ChArUco boards made by OpenCV before 4.6 (or calib.io) with an even number of rows use the
        legacy layout; a mismatch finds markers but no corners.
    """

    kind: str = "charuco"
    squares_x: int = 7
    squares_y: int = 5
    square_m: float = 0.035
    marker_m: float = 0.026
    dictionary: str = "DICT_5X5_100"
    legacy: bool = False

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"board kind must be one of {KINDS}, got {self.kind!r}")
        for name in ("squares_x", "squares_y"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 3:
                raise ValueError(f"{name} must be an integer >= 3, got {value!r}")
            object.__setattr__(self, name, int(value))
        if not (isinstance(self.square_m, (int, float)) and 0 < self.square_m < 1):
            raise ValueError(f"square_m must be between 0 and 1 metre, got {self.square_m!r}")
        object.__setattr__(self, "square_m", float(self.square_m))
        if self.kind == "charuco":
            if not (isinstance(self.marker_m, (int, float)) and 0 < self.marker_m < self.square_m):
                raise ValueError(f"marker_m must be positive and smaller than square_m ({self.square_m}), "
                                 f"got {self.marker_m!r}")
            object.__setattr__(self, "marker_m", float(self.marker_m))
            if self.dictionary not in aruco_dictionary_names():
                raise ValueError(f"dictionary must be an OpenCV ArUco dictionary such as DICT_5X5_100, "
                                 f"got {self.dictionary!r}")
            available = self.aruco_dictionary().bytesList.shape[0]
            needed = (self.squares_x * self.squares_y) // 2
            if needed > available:
                raise ValueError(f"a {self.squares_x}x{self.squares_y} ChArUco board needs {needed} markers, "
                                 f"{self.dictionary} has {available}")

    # -- geometry ---------------------------------------------------------------------------------------------
    @property
    def inner_corners(self):
        """(columns, rows) of inner corners, the chessboard ``patternSize`` OpenCV expects."""
        return (self.squares_x - 1, self.squares_y - 1)

    @property
    def n_corners(self):
        return (self.squares_x - 1) * (self.squares_y - 1)

    @property
    def size_m(self):
        """(width, height) of the squared area in metres."""
        return (self.squares_x * self.square_m, self.squares_y * self.square_m)

    def object_points(self):
        """ndarray, shape (N, 3): every inner corner in the board frame, corner id order (row by row)."""
        cols, rows = self.inner_corners
        j, i = np.mgrid[0:rows, 0:cols]
        pts = np.stack([(i.ravel() + 1) * self.square_m, (j.ravel() + 1) * self.square_m,
                        np.zeros(cols * rows)], axis=1)
        return pts.astype(float)

    def aruco_dictionary(self):
        return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))

    def cv_board(self):
        """The ``cv2.aruco.CharucoBoard`` (ChArUco only)."""
        if self.kind != "charuco":
            raise ValueError("cv_board() is for ChArUco boards; a chessboard has no ArUco board object")
        board = cv2.aruco.CharucoBoard((self.squares_x, self.squares_y), self.square_m, self.marker_m,
                                       self.aruco_dictionary())
        board.setLegacyPattern(bool(self.legacy))
        return board

    def describe(self):
        """One line for humans, e.g. "ChArUco 7x5 squares of 35 mm, markers 26 mm, DICT_5X5_100"."""
        sq = f"{self.squares_x}x{self.squares_y} squares of {self.square_m * 1000:g} mm"
        if self.kind == "chessboard":
            return f"chessboard {sq} ({self.inner_corners[0]}x{self.inner_corners[1]} inner corners)"
        legacy = ", legacy layout" if self.legacy else ""
        return f"ChArUco {sq}, markers {self.marker_m * 1000:g} mm, {self.dictionary}{legacy}"

    # -- description files ------------------------------------------------------------------------------------
    def to_dict(self):
        d = asdict(self)
        if self.kind == "chessboard":
            del d["marker_m"], d["dictionary"], d["legacy"]
        return d

    @classmethod
    def from_dict(cls, d, *, path="board", where=""):
        """The board described by the mapping ``d`` read from ``path`` (its fields under ``where``, e.g.
        ``"board"`` inside a rig file); missing fields take the defaults; FileFormatError names the field."""
        r = FieldReader(path)
        d = r.object(d, None, where or "board")
        r.known(d, set(cls.__dataclass_fields__) | {"format", "version"}, where)
        default = cls()
        kind = r.string(d, "kind", where, choices=KINDS, default=default.kind)
        values = {"kind": kind,
                  "squares_x": r.integer(d, "squares_x", where, lo=3, hi=1000, default=default.squares_x),
                  "squares_y": r.integer(d, "squares_y", where, lo=3, hi=1000, default=default.squares_y),
                  "square_m": r.number(d, "square_m", where, positive=True, hi=1, default=default.square_m)}
        if kind == "charuco":
            values.update(marker_m=r.number(d, "marker_m", where, positive=True, hi=1, default=default.marker_m),
                          dictionary=r.string(d, "dictionary", where, default=default.dictionary),
                          legacy=r.boolean(d, "legacy", where, default=default.legacy))
        with r.checking(where or "board"):
            return cls(**values)


def save_board_json(spec, path):
    doc = {"format": BOARD_FORMAT, "version": BOARD_VERSION, **spec.to_dict()}
    atomic_write_json(path, doc)


def load_board_json(path):
    """Read a board description written by :func:`save_board_json`; FileFormatError names the file and field."""
    path = Path(path)
    doc = read_versioned_json(path, BOARD_FORMAT, BOARD_VERSION, what="board file", max_bytes=MAX_FILE_BYTES)
    return BoardSpec.from_dict(doc, path=path)


# -- drawing ------------------------------------------------------------------------------------------------------
def _px(metres, dpi):
    return int(round(metres * 1000 / MM_PER_INCH * dpi))


def draw_board(spec, *, dpi=300, margin_m=0.01, label=True):
    """The board as a grey uint8 image at ``dpi`` (true size when printed at 100 %), with a white margin of
    ``margin_m`` and, if there is room, a line of text in the bottom margin describing the board.

    Returns ndarray, shape (H, W), uint8.
    """
    if not (isinstance(dpi, (int, float)) and 30 <= dpi <= 2400):
        raise ValueError(f"dpi must be between 30 and 2400, got {dpi!r}")
    if not (isinstance(margin_m, (int, float)) and 0 <= margin_m < 1):
        raise ValueError(f"margin_m must be between 0 and 1 metre, got {margin_m!r}")
    sq = _px(spec.square_m, dpi)
    if sq < 8:
        raise ValueError(f"at {dpi} dpi a {spec.square_m * 1000:g} mm square is only {sq} px; raise dpi")
    margin = _px(margin_m, dpi)
    w, h = spec.squares_x * sq, spec.squares_y * sq
    if spec.kind == "charuco":
        inner = spec.cv_board().generateImage((w, h), marginSize=0, borderBits=1)
    else:
        j, i = np.mgrid[0:h, 0:w]
        inner = np.where(((i // sq) + (j // sq)) % 2 == 0, 0, 255).astype(np.uint8)
    image = np.full((h + 2 * margin, w + 2 * margin), 255, np.uint8)
    image[margin:margin + h, margin:margin + w] = inner
    if label and margin > 0:
        text = f"puppetcam {spec.describe()} - print at 100 %"
        scale = 1.0
        (tw, th), _ = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
        scale = min(0.5 * margin / th, (w * 0.9) / tw)
        thickness = max(1, int(round(scale * 1.5)))
        (tw, th), _ = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, thickness)
        if th >= 6:
            org = (margin, margin + h + (margin + th) // 2)
            cv2.putText(image, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, 96, thickness, cv2.LINE_AA)
    return image


def _png_with_dpi(image, dpi):
    ok, buf = cv2.imencode(".png", image)
    if not ok:
        raise ValueError("PNG encoding failed")
    data = buf.tobytes()
    ppm = int(round(dpi / 0.0254))
    payload = struct.pack(">IIB", ppm, ppm, 1)
    chunk = struct.pack(">I", len(payload)) + b"pHYs" + payload
    chunk += struct.pack(">I", zlib.crc32(b"pHYs" + payload) & 0xFFFFFFFF)
    ihdr_end = 8 + 8 + 13 + 4  # signature, IHDR length+type, IHDR data, CRC
    return data[:ihdr_end] + chunk + data[ihdr_end:]


def save_board_png(spec, path, *, dpi=300, margin_m=0.01, label=True):
    """Write the board PNG (with its dpi recorded, so viewers print it at true size); returns the image."""
    if math.isnan(dpi):
        raise ValueError("dpi must be a number")
    image = draw_board(spec, dpi=dpi, margin_m=margin_m, label=label)
    atomic_write_bytes(path, _png_with_dpi(image, dpi))
    return image
