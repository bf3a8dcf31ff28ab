"""A strict pure-Python reader of the OpenCV FileStorage YAML that calibration files are written in.

OpenCV's own parser (``cv2.FileStorage``) corrupts the heap on some malformed files (a matrix whose ``cols`` is
missing or renamed: the process aborts a few loads later), so a file from outside never reaches it. This reader
knows the subset OpenCV writes, and its calibration samples write, and refuses everything else with a
FileFormatError naming the line; it only builds Python values, so no input can corrupt memory. puppetcam still
*writes* with ``cv2.FileStorage``, so OpenCV reads our files.

The subset: a ``%YAML:1.0`` or ``%YAML 1.2`` directive, ``---``; block maps ``key: value`` nested by
indentation; block sequences ``- item``; flow sequences ``[ ... ]`` and flow maps ``{ ... }`` (spanning lines);
plain, 'single' and "double" quoted scalars; ``#`` comments; the tags ``!!opencv-matrix`` (rows, cols, dt,
data) and ``!!opencv-nd-matrix`` (sizes, dt, data). Plain scalars become int, float (``.Nan``, ``.Inf``) or str,
as OpenCV reads them. Keys given twice, tabs in indentation, unknown tags and matrices whose data do not fill
rows x cols x channels are errors. Sizes are bounded: the file (see :data:`MAX_BYTES`) and the nesting depth.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from .. import FileFormatError

MAX_BYTES = 16 * 2**20  # an OpenCV calibration with image points of 100 views is well under 1 MiB
MAX_DEPTH = 16
MAX_CHANNELS = 64
INT_TYPES = "ucwsinbUIlL"  # OpenCV's dt letters of integer element types (4.x and 5.x)
FLOAT_TYPES = "fdhH"
_DT = re.compile(rf"([1-9][0-9]?)?([{INT_TYPES}{FLOAT_TYPES}])")
_KEY = re.compile(r'(?:([A-Za-z_][\w\-]*)|"((?:[^"\\]|\\.)*)")[ \t]*:(?:[ \t]+|$)')
_INT = re.compile(r"[-+]?[0-9]+")
_FLOAT = re.compile(r"[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+|[0-9]+)(?:[eE][-+]?[0-9]+)?")
_SPECIAL = {".nan": math.nan, ".inf": math.inf, "+.inf": math.inf, "-.inf": -math.inf}
_ESCAPES = {"n": "\n", "t": "\t", "r": "\r", "0": "\0", "\\": "\\", '"': '"', "'": "'", "/": "/", "b": "\b",
            "f": "\f", " ": " "}


@dataclass(frozen=True)
class Matrix:
    """An ``!!opencv-matrix``: data : ndarray, shape (rows, cols) or (rows, cols, channels) (``!!opencv-nd-matrix``:
    its sizes), float64 for floating dt, int64 for integer dt; dt : OpenCV's element type letter."""

    dt: str
    channels: int
    data: np.ndarray


class _Parser:
    def __init__(self, text, path):
        self.path = path
        self.lines = []  # (line number, indent, content without comment)
        self.i = 0
        started = False
        for n, raw in enumerate(text.split("\n"), 1):
            line = raw.rstrip("\r")
            body = line.lstrip(" ")
            if body.startswith("\t") or (body and "\t" in line[:len(line) - len(body)]):
                raise self.fail(n, "a tab in the indentation (YAML indents with spaces)")
            body = self.strip_comment(body).rstrip()
            if not body:
                continue
            if not started and not self.lines:
                if body.startswith("%"):
                    if not re.fullmatch(r"%YAML[: ]1\.[0-9]+", body):
                        raise self.fail(n, f"unknown directive {_short(body)}")
                    continue
                if body == "---":
                    started = True
                    continue
            if body in ("---", "...") and len(line) == len(body):
                if body == "...":
                    break
                raise self.fail(n, "a second document (---): a calibration file holds one")
            self.lines.append((n, len(line) - len(line.lstrip(" ")), body))

    def fail(self, line, problem):
        return FileFormatError(self.path, f"line {line}" if line else "", problem)

    @staticmethod
    def strip_comment(body):
        if "#" not in body:
            return body
        quote, escaped = None, False
        for k, ch in enumerate(body):
            if quote:
                if escaped:
                    escaped = False
                elif ch == "\\" and quote == '"':
                    escaped = True
                elif ch == quote:
                    quote = None
            elif ch in "\"'" and (k == 0 or body[k - 1] in " \t[{,:"):
                quote = ch
            elif ch == "#" and (k == 0 or body[k - 1] in " \t"):
                return body[:k]
        return body

    # --- block structure -------------------------------------------------------------------------------------
    def document(self):
        if not self.lines:
            return {}
        n, indent, body = self.lines[0]
        if body.startswith("- ") or body == "-" or body[0] in "[{":
            raise self.fail(n, "the document must be a map of 'key: value' lines")
        value = self.block(indent, 0)
        if self.i < len(self.lines):
            raise self.fail(self.lines[self.i][0], "unexpected indentation")
        return value

    def block(self, indent, depth):
        if depth > MAX_DEPTH:
            raise self.fail(self.lines[self.i][0], f"nested more than {MAX_DEPTH} deep")
        body = self.lines[self.i][2]
        if body == "-" or body.startswith("- "):
            return self.sequence(indent, depth)
        return self.mapping(indent, depth)

    def mapping(self, indent, depth):
        out = {}
        while self.i < len(self.lines):
            n, ind, body = self.lines[self.i]
            if ind < indent:
                break
            if ind > indent:
                raise self.fail(n, "unexpected indentation")
            if body == "-" or body.startswith("- "):
                raise self.fail(n, "a '- item' where a 'key: value' belongs")
            m = _KEY.match(body)
            if not m:
                raise self.fail(n, f"expected 'key: value', got {_short(body)}")
            key = m.group(1) if m.group(1) is not None else self.unquote(m.group(2), n)
            if key in out:
                raise self.fail(n, f"the key {key!r} appears twice")
            self.i += 1
            out[key] = self.value(body[m.end():], n, indent, depth)
        return out

    def sequence(self, indent, depth):
        out = []
        while self.i < len(self.lines):
            n, ind, body = self.lines[self.i]
            if ind < indent:
                break
            if ind > indent:
                raise self.fail(n, "unexpected indentation")
            if not (body == "-" or body.startswith("- ")):
                break  # the map holding this sequence (at the same indentation) goes on
            rest = body[1:].lstrip(" ")
            if rest and _KEY.match(rest):  # "- key: value": a map whose first line starts after the dash
                self.lines[self.i] = (n, ind + len(body) - len(rest), rest)
                out.append(self.block(ind + len(body) - len(rest), depth + 1))
            else:
                self.i += 1
                out.append(self.value(rest, n, indent, depth, in_sequence=True))
        return out

    def value(self, rest, n, indent, depth, *, in_sequence=False):
        """The value after 'key:' or '- ' on line ``n`` (nested lines, when any, follow; a map's value may be a
        sequence at the map's own indentation)."""
        tag = None
        if rest.startswith("!"):
            tag, _, rest = rest.partition(" ")
            rest = rest.lstrip(" ")
            if tag not in ("!!opencv-matrix", "!!opencv-nd-matrix"):
                raise self.fail(n, f"unsupported tag {_short(tag)}")
        if not rest:
            nested = self.i < len(self.lines) and (self.lines[self.i][1] > indent or (
                tag is None and not in_sequence and self.lines[self.i][1] == indent
                and (self.lines[self.i][2] == "-" or self.lines[self.i][2].startswith("- "))))
            value = self.block(self.lines[self.i][1], depth + 1) if nested else None
        elif rest[0] in "[{":
            value = self.flow(rest, n, indent, depth)
        else:
            value = self.scalar(rest, n)
        return self.matrix(value, tag, n) if tag else value

    # --- flow collections and scalars ------------------------------------------------------------------------
    def flow(self, rest, n, indent, depth):
        parts, balance = [rest], _Balance()
        while not balance.feed(parts[-1]):  # the collection goes on over the next, more indented, lines
            if self.i >= len(self.lines) or self.lines[self.i][1] <= indent:
                raise self.fail(n, f"'{rest[0]}' is never closed")
            parts.append(self.lines[self.i][2])
            self.i += 1
        text = " ".join(parts)
        tokens = _FLOW_TOKEN.findall(text)
        if "".join(tokens).replace(" ", "") != text.replace(" ", "").replace("\t", ""):
            raise self.fail(n, f"cannot read the flow collection {_short(text)}")
        tokens = [t for t in tokens if t.strip()]
        value, k = self.flow_item(tokens, 0, n, depth)
        if k != len(tokens):
            raise self.fail(n, f"unexpected {_short(tokens[k])} after the collection")
        return value

    def flow_item(self, tokens, k, n, depth):
        if depth > MAX_DEPTH:
            raise self.fail(n, f"nested more than {MAX_DEPTH} deep")
        if k >= len(tokens):
            raise self.fail(n, "the collection ends early")
        tok = tokens[k]
        if tok not in "[{":
            if tok in ",]}:":
                raise self.fail(n, f"unexpected {tok!r}")
            return self.scalar(tok, n), k + 1
        closing, out = ("]", []) if tok == "[" else ("}", {})
        k += 1
        while True:
            if k < len(tokens) and tokens[k] == closing:
                return out, k + 1
            if tok == "[":
                item, k = self.flow_item(tokens, k, n, depth + 1)
                out.append(item)
            else:
                if k + 1 >= len(tokens) or tokens[k] in "[]{},:" or tokens[k + 1] != ":":
                    raise self.fail(n, "expected 'key: value' in a flow map")
                key = self.scalar(tokens[k], n)
                if not isinstance(key, str) or key in out:
                    raise self.fail(n, f"bad or repeated key {_short(tokens[k])} in a flow map")
                out[key], k = self.flow_item(tokens, k + 2, n, depth + 1)
            if k < len(tokens) and tokens[k] == ",":
                k += 1
            elif not (k < len(tokens) and tokens[k] == closing):
                raise self.fail(n, f"expected ',' or {closing!r}")

    def unquote(self, body, n):
        if "\\" not in body:
            return body
        out, k = [], 0
        while k < len(body):
            ch = body[k]
            if ch != "\\":
                out.append(ch)
                k += 1
                continue
            esc = body[k + 1:k + 2]
            if esc in _ESCAPES:
                out.append(_ESCAPES[esc])
                k += 2
            elif esc in ("x", "u") and re.fullmatch(r"[0-9a-fA-F]+", body[k + 2:k + (4 if esc == "x" else 6)] or "-"):
                width = 2 if esc == "x" else 4
                out.append(chr(int(body[k + 2:k + 2 + width], 16)))
                k += 2 + width
            else:
                raise self.fail(n, f"unknown escape {_short(body[k:k + 2])} in a string")
        return "".join(out)

    def scalar(self, text, n):
        text = text.strip()
        if text[:1] == '"':
            if len(text) < 2 or not text.endswith('"') or _odd_backslashes(text[:-1]):
                raise self.fail(n, f"unterminated string {_short(text)}")
            return self.unquote(text[1:-1], n)
        if text[:1] == "'":
            if len(text) < 2 or not text.endswith("'"):
                raise self.fail(n, f"unterminated string {_short(text)}")
            return text[1:-1].replace("''", "'")
        if text[:1] in "!&*|>@`":
            raise self.fail(n, f"unsupported YAML {_short(text)} (tags, anchors, aliases and block scalars are not "
                               f"read)")
        if _INT.fullmatch(text):
            if len(text.lstrip("+-")) > 19 or abs(int(text)) >= 2**63:
                raise self.fail(n, f"the integer {_short(text)} is too large (at most 2**63)")
            return int(text)
        if _FLOAT.fullmatch(text):
            x = float(text)
            if math.isinf(x):
                raise self.fail(n, f"the number {_short(text)} is too large for a float")
            return x
        if text.lower() in _SPECIAL:
            return _SPECIAL[text.lower()]
        return text

    def matrix(self, value, tag, n):
        if not isinstance(value, dict):
            raise self.fail(n, f"{tag} must be a map of rows, cols, dt and data")
        keys = ("sizes", "dt", "data") if tag == "!!opencv-nd-matrix" else ("rows", "cols", "dt", "data")
        for key in keys:
            if key not in value:
                raise self.fail(n, f"{tag} without '{key}'")
        extra = sorted(set(value) - set(keys))
        if extra:
            raise self.fail(n, f"{tag} with an unknown field {extra[0]!r} (it holds {', '.join(keys)})")
        dt = value["dt"]
        m = _DT.fullmatch(dt) if isinstance(dt, str) else None
        if not m:
            raise self.fail(n, f"{tag}: unknown element type dt {_short(str(dt))}")
        channels = int(m.group(1) or 1)
        if channels > MAX_CHANNELS:
            raise self.fail(n, f"{tag}: {channels} channels (at most {MAX_CHANNELS})")
        if tag == "!!opencv-nd-matrix":
            sizes = value["sizes"]
            if not (isinstance(sizes, list) and 1 <= len(sizes) <= 8 and all(_count(s) for s in sizes)):
                raise self.fail(n, f"{tag}: sizes must be a list of 1 to 8 counts")
        else:
            sizes = [value["rows"], value["cols"]]
            for key, size in zip(("rows", "cols"), sizes):
                if not _count(size):
                    raise self.fail(n, f"{tag}: {key} must be a count >= 0, got {_short(str(size))}")
        data = value["data"]
        if not isinstance(data, list):
            raise self.fail(n, f"{tag}: data must be a [ ... ] list of numbers")
        expected = math.prod(sizes) * channels
        if len(data) != expected:
            raise self.fail(n, f"{tag}: data holds {len(data)} numbers, its size {'x'.join(map(str, sizes))}"
                               f"{f'x{channels}' if channels > 1 else ''} needs {expected}")
        integer = m.group(2) in INT_TYPES
        for x in data:
            if isinstance(x, bool) or not isinstance(x, int if integer else (int, float)):
                raise self.fail(n, f"{tag}: data must hold {'integers' if integer else 'numbers'}, got "
                                   f"{_short(repr(x))}")
        shape = list(sizes) + ([channels] if channels > 1 else [])
        return Matrix(m.group(2), channels, np.array(data, dtype=np.int64 if integer else float).reshape(shape))


_FLOW_TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|\'(?:[^\']|\'\')*\'|[\[\]{},]|:(?=[\s\[{"\']|$)|:|[^\[\]{},:\s"\']'
                         r'(?:[^\[\]{},:]*[^\[\]{},:\s])?|\s+')


class _Balance:
    """Brackets still open over the lines fed so far (quotes respected)."""

    def __init__(self):
        self.depth, self.quote, self.escaped = 0, None, False

    def feed(self, text):
        prev = " "
        for ch in text:
            if self.quote:
                if self.escaped:
                    self.escaped = False
                elif ch == "\\" and self.quote == '"':
                    self.escaped = True
                elif ch == self.quote:
                    self.quote = None
            elif ch in "\"'" and prev in " \t[{,:":  # a quote inside a plain scalar (Bob's) opens nothing
                self.quote = ch
            elif ch in "[{":
                self.depth += 1
            elif ch in "]}":
                self.depth -= 1
            prev = ch
        return self.depth <= 0 and self.quote is None


def _odd_backslashes(text):
    return (len(text) - len(text.rstrip("\\"))) % 2 == 1


def _count(x):
    return isinstance(x, int) and not isinstance(x, bool) and 0 <= x < 2**31


def _short(text, n=40):
    text = " ".join(str(text).split())
    return repr(text if len(text) <= n else text[:n - 1] + "\u2026")


def parse(text, path):
    """The document of OpenCV YAML ``text`` (read from ``path``, for messages): a dict of int, float, str, list,
    dict and :class:`Matrix` values. FileFormatError names the line of the first problem."""
    if not text.strip():
        raise FileFormatError(path, "", "the file is empty")
    head = text.lstrip()[:64]
    if head.startswith("<"):
        raise FileFormatError(path, "", "an XML file: puppetcam reads OpenCV calibration files in YAML (save it "
                                        "as .yaml with OpenCV)")
    if head.startswith("{"):
        raise FileFormatError(path, "", "a JSON file: puppetcam reads OpenCV calibration files in YAML (save it "
                                        "as .yaml with OpenCV)")
    return _Parser(text, path).document()
