"""Typed, range-checked access to the fields of a parsed file: the one field reader every puppetcam reader uses.

A :class:`FieldReader` is made for one file; each method takes a container and a key and returns the checked
value, or raises :class:`puppetcam.FileFormatError` naming the file and the field (``cameras[1].K``)::

    r = FieldReader(path)
    doc = read_json(path, what="rig file")
    r.header(doc, "puppetcam.rig", 1)
    for i, cam in enumerate(r.list(doc, "cameras", min_len=2)):
        where = f"cameras[{i}]"
        width = r.integer(cam, "image_width", where, lo=1, hi=100_000)
        K = r.array(cam, "K", where, shape=(3, 3))
        rms = r.number(cam, "rms_px", where, lo=0, default=math.nan)

Conventions, the same in every method:

- ``doc`` is an object (dict) and ``key`` a name, or ``doc`` a list and ``key`` an index; ``key=None`` checks
  ``doc`` itself, named ``where``. A ``doc`` of the wrong kind is an error named ``where``.
- ``default``: without one the field is required (missing: "missing"; null: "must be ..., got null"). With one,
  a missing field *or a null* gives ``default`` unchecked (puppetcam's writers write null for "none").
- Numbers: ``true``/``false`` is never a number, a string never a number ("0.3" is refused), an integer field
  refuses 3.0; numbers must be finite unless ``finite=False``; ``lo``/``hi`` are inclusive bounds and
  ``positive=True`` asks for > 0. Integers are limited to 64 bits.
- Messages are one line and quote values shortly (:func:`describe`).
"""

from __future__ import annotations

import math
import reprlib
from contextlib import contextmanager

import numpy as np

from . import FileFormatError

REQUIRED = object()  # the default of ``default``: the field must be present
_MAX_INT = 2**63
_NUMBER = (int, float, np.integer, np.floating)
_BOOL = (bool, np.bool_)

_repr = reprlib.Repr()
_repr.maxlevel, _repr.maxlist, _repr.maxdict, _repr.maxstring, _repr.maxother, _repr.maxlong = 2, 4, 3, 40, 30, 30


def error_line(exc, limit=400):
    """The one-line message of an error, as the command line and a batch's summary print it (whitespace runs and
    newlines become one space, at most ``limit`` characters)."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= limit else text[:limit - 1] + "\u2026"


def describe(value):
    """A short one-line description of a value found in a file, for messages: ``null``, ``'0.3'``, ``a list [1, 2]``."""
    if value is None:
        return "null"
    if isinstance(value, _BOOL):
        return "true" if value else "false"
    try:
        shown = _repr.repr(value)
    except (ValueError, RecursionError):  # an integer too long to print
        shown = "a very long number"
    if isinstance(value, (list, tuple)):
        return f"a list {shown}" if value else "an empty list"
    if isinstance(value, dict):
        return f"an object {shown}" if value else "an empty object"
    return shown


def _range_text(lo, hi, positive):
    if lo is not None and hi is not None:
        return f" in [{lo:g}, {hi:g}]"
    if positive:
        return " > 0" if hi is None else f" in (0, {hi:g}]"
    if lo is not None:
        return f" >= {lo:g}"
    if hi is not None:
        return f" <= {hi:g}"
    return ""


class FieldReader:
    """Checked access to the fields of one file's parsed document (see the module docstring)."""

    def __init__(self, path):
        self.path = path

    def fail(self, field, problem):
        """The FileFormatError for ``field`` (to raise)."""
        return FileFormatError(self.path, field, problem)

    @staticmethod
    def name(where, key):
        """The field name of ``key`` inside ``where``: ``cameras[1].K``."""
        if key is None:
            return where
        if isinstance(key, int):
            return f"{where}[{key}]"
        return f"{where}.{key}" if where else str(key)

    def _get(self, doc, key, where, default):
        """(field name, value, use the default?)"""
        if key is None:
            field, value, present = where, doc, True
        else:
            field = self.name(where, key)
            if isinstance(key, int):
                if not isinstance(doc, list):
                    raise self.fail(where, f"must be a list, got {describe(doc)}")
                present = 0 <= key < len(doc)
            else:
                if not isinstance(doc, dict):
                    raise self.fail(where, f"must be an object, got {describe(doc)}")
                present = key in doc
            value = doc[key] if present else None
        if value is None and default is not REQUIRED:
            return field, None, True
        if not present:
            raise self.fail(field, "missing")
        return field, value, False

    def value(self, doc, key=None, where="", *, default=REQUIRED):
        """The field as it is, only checked to be present."""
        field, value, use_default = self._get(doc, key, where, default)
        return default if use_default else value

    # --- scalars ---------------------------------------------------------------------------------------------
    def _real(self, field, value, lo, hi, positive, finite, what="a number"):
        if isinstance(value, _BOOL) or not isinstance(value, _NUMBER):
            raise self.fail(field, f"must be {what}{_range_text(lo, hi, positive)}, got {describe(value)}")
        try:
            x = float(value)
        except OverflowError:
            raise self.fail(field, f"must be {what}{_range_text(lo, hi, positive)}, got {describe(value)} (too "
                                   f"large)") from None
        if finite and not math.isfinite(x):
            raise self.fail(field, f"must be a finite number, got {describe(value)}")
        if (lo is not None and not x >= lo) or (hi is not None and not x <= hi) or (positive and not x > 0):
            raise self.fail(field, f"must be {what}{_range_text(lo, hi, positive)}, got {describe(value)}")
        return x

    def number(self, doc, key=None, where="", *, default=REQUIRED, lo=None, hi=None, positive=False, finite=True):
        """A number (int or float, never a bool or a string), as a float."""
        field, value, use_default = self._get(doc, key, where, default)
        return default if use_default else self._real(field, value, lo, hi, positive, finite)

    def integer(self, doc, key=None, where="", *, default=REQUIRED, lo=None, hi=None):
        """An integer (not a bool, not a float such as 3.0), within 64 bits and ``lo``..``hi``."""
        field, value, use_default = self._get(doc, key, where, default)
        if use_default:
            return default
        if isinstance(value, _BOOL) or not isinstance(value, (int, np.integer)):
            raise self.fail(field, f"must be an integer{_range_text(lo, hi, False)}, got {describe(value)}")
        n = int(value)
        if not -_MAX_INT < n < _MAX_INT or (lo is not None and n < lo) or (hi is not None and n > hi):
            raise self.fail(field, f"must be an integer{_range_text(lo, hi, False)}, got {describe(value)}")
        return n

    def boolean(self, doc, key=None, where="", *, default=REQUIRED):
        """``true`` or ``false`` (a number or a list is not taken for one)."""
        field, value, use_default = self._get(doc, key, where, default)
        if use_default:
            return default
        if not isinstance(value, _BOOL):
            raise self.fail(field, f"must be true or false, got {describe(value)}")
        return bool(value)

    def string(self, doc, key=None, where="", *, default=REQUIRED, choices=None, pattern=None, nonempty=False,
               max_len=None, hint=""):
        """A string; ``choices`` (a collection) or ``pattern`` (a compiled regex, matched whole) restrict it."""
        field, value, use_default = self._get(doc, key, where, default)
        if use_default:
            return default
        if not isinstance(value, str):
            raise self.fail(field, f"must be a string{hint}, got {describe(value)}")
        if choices is not None and value not in choices:
            raise self.fail(field, f"must be one of {', '.join(map(str, choices))}; got {describe(value)}")
        if pattern is not None and not pattern.fullmatch(value):
            raise self.fail(field, f"must look like {hint or pattern.pattern}, got {describe(value)}")
        if nonempty and not value:
            raise self.fail(field, "must not be empty")
        if max_len is not None and len(value) > max_len:
            raise self.fail(field, f"must be at most {max_len} characters, got {len(value)}")
        return value

    # --- containers ------------------------------------------------------------------------------------------
    def object(self, doc, key=None, where="", *, default=REQUIRED):
        """An object (a dict; a TOML table)."""
        field, value, use_default = self._get(doc, key, where, default)
        if use_default:
            return default
        if not isinstance(value, dict):
            raise self.fail(field, f"must be an object, got {describe(value)}")
        return value

    def list(self, doc, key=None, where="", *, default=REQUIRED, min_len=0, max_len=None):
        """A list (JSON array) of ``min_len`` to ``max_len`` items; the caller checks the items."""
        field, value, use_default = self._get(doc, key, where, default)
        if use_default:
            return default
        if not isinstance(value, list):
            raise self.fail(field, f"must be a list, got {describe(value)}")
        if len(value) < min_len or (max_len is not None and len(value) > max_len):
            bound = f"at least {min_len}" if max_len is None else f"{min_len} to {max_len}"
            if max_len == min_len:
                bound = str(min_len)
            raise self.fail(field, f"must hold {bound} items, got {len(value)}")
        return value

    def array(self, doc, key=None, where="", *, shape, default=REQUIRED, nullable=False, finite=True, lo=None,
              hi=None):
        """Nested lists of numbers as a float64 ndarray of ``shape`` (None: any length along that axis).

        nullable : null for a number, or for a whole innermost row, reads as NaN. ``lo``/``hi`` bound every
        number (NaN from null excepted). The first bad item is named: ``K[2][1]``.
        """
        field, value, use_default = self._get(doc, key, where, default)
        if use_default:
            return default
        dims = [None] * len(shape)
        flat = []

        def walk(v, axis, name):
            if axis == len(shape):
                flat.append(math.nan if v is None and nullable else self._real(name, v, lo, hi, False, finite))
                return
            if v is None and nullable and axis == len(shape) - 1:  # a whole row missing
                n = shape[axis] if shape[axis] is not None else dims[axis]
                if n is None:
                    raise self.fail(name, f"must be {_shape_text(shape[axis:])} of numbers, got null")
                flat.extend([math.nan] * n)
                return
            want = shape[axis] if shape[axis] is not None else dims[axis]
            if not isinstance(v, list) or (want is not None and len(v) != want):
                raise self.fail(name, f"must be {_shape_text(shape[axis:])} of numbers, got {describe(v)}")
            dims[axis] = len(v)
            for i, item in enumerate(v):
                walk(item, axis + 1, f"{name}[{i}]")

        walk(value, 0, field)
        out = np.array(flat, dtype=float)
        return out.reshape([d if d is not None else (s if s is not None else 0) for d, s in zip(dims, shape)])

    def rotation(self, doc, key=None, where="", *, default=REQUIRED):
        """A 3x3 rotation matrix, checked by :func:`puppetcam.model.rotations.check_rotation_matrix`."""
        # (imported here: the model package's own readers import this module)
        from .model.rotations import check_rotation_matrix

        field = self.name(where, key)
        R = self.array(doc, key, where, shape=(3, 3), lo=-2.0, hi=2.0, default=default)  # (entries lie in [-1, 1])
        if R is default:
            return default
        try:
            return check_rotation_matrix(R, name=field)
        except ValueError as exc:  # its message starts with the name, which the FileFormatError puts first
            raise self.fail(field, str(exc).removeprefix(field).lstrip()) from None

    # --- documents -------------------------------------------------------------------------------------------
    def header(self, doc, fmt, versions, *, what=""):
        """Check ``format`` is ``fmt`` and ``version`` one this puppetcam reads (an int or a tuple of them);
        returns the version. ``what`` (e.g. "puppetcam project") is named when the format is wrong."""
        reads = (versions,) if isinstance(versions, int) else tuple(versions)
        if not isinstance(doc, dict):
            raise self.fail("format", f"expected {fmt!r}, got {type(doc).__name__!r}" + (f": not a {what}" if what
                                                                                        else ""))
        got = doc.get("format")
        if got != fmt:
            raise self.fail("format", f"expected {fmt!r}, got {describe(got)}" + (f": not a {what}" if what else ""))
        version = doc.get("version")
        if isinstance(version, _BOOL) or not isinstance(version, int) or version not in reads:
            newer = (" (written by a newer puppetcam: upgrade)"
                     if isinstance(version, int) and not isinstance(version, _BOOL) and version > max(reads) else "")
            listed = " or ".join(map(str, reads))
            raise self.fail("version", f"unsupported version {describe(version)}; this puppetcam reads version "
                                       f"{listed}{newer}")
        return version

    def known(self, doc, keys, where=""):
        """FileFormatError naming the first field of ``doc`` not in ``keys`` (a misspelt field is not ignored)."""
        unknown = sorted(k for k in doc if k not in keys)
        if unknown:
            raise self.fail(self.name(where, unknown[0]), f"unknown field (known: {', '.join(sorted(keys))})")

    @contextmanager
    def checking(self, where):
        """Turn a ValueError of a value's own checks (a constructor's) into a FileFormatError naming ``where``."""
        try:
            yield
        except FileFormatError:
            raise
        except ValueError as exc:
            raise self.fail(where, str(exc)) from None


def _shape_text(shape):
    if len(shape) == 1:
        return f"a list of {shape[0]}" if shape[0] is not None else "a list"
    return "an array " + "x".join("N" if n is None else str(n) for n in shape)
