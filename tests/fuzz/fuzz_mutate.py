"""Seeded mutations of puppetcam's files, for the fuzz tests and the measuring script (imports no puppetcam).

Every mutator takes ``rnd``: a ``random.Random`` (seeded runs, the measuring script) or the one Hypothesis
draws (``st.randoms(use_true_random=False)``), so the same code serves both and Hypothesis can shrink a failure.

- :func:`mutate_tree` changes a parsed JSON/TOML document the way a careless edit, a bad tool or an attacker
  would: fields deleted, retyped (null, a list where a string belongs, numbers as strings), nested deeper,
  numbers made huge, NaN, infinite, negative, strings made long or non-ASCII, keys renamed or added;
  :func:`to_json` / :func:`to_toml` write it back (NaN, Infinity, 10**400 and 5000-deep nesting included).
- :func:`mutate_yaml` does the same, line by line, to OpenCV FileStorage YAML (keys renamed: ``cols`` ->
  ``colz``, values replaced, data lists cut, indentation broken).
- :func:`mutate_bytes` flips bits, truncates, inserts random and non-UTF-8 bytes.
"""

from __future__ import annotations

import copy
import json
import math
import re

NUMBERS = [0, -1, 1, 2, -0.0, 0.5, 3.5, 7, 2**31, 2**63, 2**64 + 1, 1e6, 1e12, 1e200, 1e308, -1e308, 1e-320,
           math.nan, math.inf, -math.inf, 10**400, -(10**30)]
STRINGS = ["", "x", "\u00e9t\u00e9", "\u0000", "a" * 5000, "\U0001f642" * 20, "../../etc/passwd", "#ff00zz",
           "#FF00AA", "ZXY", "ZZZ", "pelvis", "1.5", "true", "null", "line\nbreak", "\ud800", "DICT_5X5_100",
           "puppetcam.project", "hinge", "ball"]
KEYS = ["format", "version", "name", "id", "K", "dist", "width", "height", "fps", "cameras", "joints", "parent",
        "points_px", "timeline", "keys", "x", "", "\u00e9", "unknown_field"]
NON_UTF8 = [b"\xff", b"\xfe\xff", b"\xc3\x28", b"\xed\xa0\x80", b"\x80", b"\xf8\x88\x80\x80\x80", b"\xc0\xaf"]
TOKENS = [b"[", b"{", b"]]]", b"}", b"\x00", b"NaN", b"1e400", b'"', b"\n", b"\t", b",", b":", b"-", b"#", b"'",
          b"999999999999999999999999999", b"null", b"inf"]


class Deep:
    """A value nested ``depth`` lists deep, written as brackets (json.dumps would recurse)."""

    def __init__(self, depth, inner=0):
        self.depth, self.inner = depth, inner


# --- trees -------------------------------------------------------------------------------------------------------

def _paths(doc, limit=4000):
    """(container, key) of every node, breadth first, at most ``limit``."""
    out, queue = [], [doc]
    while queue and len(out) < limit:
        node = queue.pop(0)
        items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
        for key, value in items:
            out.append((node, key))
            if isinstance(value, (dict, list)):
                queue.append(value)
    return out


def _pick_node(doc, rnd):
    paths = _paths(doc)
    if not paths:
        return None, None
    # prefer the structure over the bulk of long number lists: half the time a node from the first hundred
    return paths[rnd.randrange(min(len(paths), 100))] if rnd.random() < 0.5 else paths[rnd.randrange(len(paths))]


def _retyped(value, rnd):
    choice = rnd.randrange(10)
    if choice == 0:
        return None
    if choice == 1:
        return [value] if not isinstance(value, Deep) else []
    if choice == 2:
        return {"x": value}
    if choice == 3:
        return str(value) if not isinstance(value, (dict, list, Deep)) else "text"
    if choice == 4:
        return rnd.choice([True, False])
    if choice == 5:
        return []
    if choice == 6:
        return {}
    if choice == 7:
        return Deep(rnd.choice([2, 70, 200, 5000]), value if not isinstance(value, (dict, list, Deep)) else 0)
    if choice == 8:
        return rnd.choice(STRINGS)
    return rnd.choice(NUMBERS)


def _changed_number(value, rnd):
    op = rnd.randrange(6)
    if op == 0:
        return -value
    if op == 1:
        return value * rnd.choice([1e10, 1e300, -1e5, 0])
    if op == 2:
        return value + rnd.choice([0.5, 1, -1, 1e-9])
    if op == 3:
        return float(value) if isinstance(value, int) else int(value) if math.isfinite(value) and abs(value) < 1e18 \
            else value
    if op == 4:
        return rnd.choice([math.nan, math.inf, -math.inf, 10**400])
    return rnd.choice(NUMBERS)


def _mutate_once(doc, rnd):
    node, key = _pick_node(doc, rnd)
    if node is None:
        return rnd.choice(NUMBERS + STRINGS + [None, [], {}])
    value = node[key]
    op = rnd.randrange(12)
    if op == 0:  # delete
        del node[key]
    elif op in (1, 2):  # retype
        node[key] = _retyped(value, rnd)
    elif op in (3, 4) and isinstance(value, (int, float)) and not isinstance(value, bool):
        node[key] = _changed_number(value, rnd)
    elif op == 5 and isinstance(value, str):
        node[key] = rnd.choice([value * 200, value + "\u00e9\u0301", value.upper(), value[:-1], "", value + "\x00",
                                " " + value, rnd.choice(STRINGS)])
    elif op == 6 and isinstance(value, list):  # lists change length
        if value and rnd.random() < 0.5:
            del value[rnd.randrange(len(value))]
        elif value:
            value.insert(rnd.randrange(len(value) + 1), copy.deepcopy(rnd.choice(value)))
        else:
            value.append(rnd.choice(NUMBERS))
    elif op == 7 and isinstance(node, dict):  # a key renamed, or one added
        new = rnd.choice(KEYS + [key + "_", key.upper()]) if isinstance(key, str) else "x"
        node[new] = node.pop(key) if rnd.random() < 0.5 else _retyped(value, rnd)
    elif op == 8:  # nested deeper
        node[key] = Deep(rnd.choice([1, 3, 65, 1000, 5000]), value if not isinstance(value, (dict, list)) else 0) \
            if rnd.random() < 0.3 else [value]
    elif op == 9 and isinstance(value, dict) and value:  # a whole object emptied of one field or replaced
        value.pop(rnd.choice(list(value)))
    elif op == 10 and isinstance(node, list) and len(node) > 1:  # two items swapped
        other = rnd.randrange(len(node))
        node[key], node[other] = node[other], node[key]
    else:
        node[key] = rnd.choice(NUMBERS + STRINGS + [None, True, [], {}])
    return doc


def mutate_tree(doc, rnd, *, max_changes=3):
    """A mutated deep copy of ``doc`` (1 to ``max_changes`` changes)."""
    doc = copy.deepcopy(doc)
    for _ in range(1 + rnd.randrange(max_changes)):
        doc = _mutate_once(doc, rnd)
    return doc


def _with_deep(doc, render):
    """Replace each Deep by a placeholder, render, then put the brackets in."""
    deeps = []

    def swap(v):
        if isinstance(v, Deep):
            deeps.append(v)
            return f"@@DEEP{len(deeps) - 1}@@"
        if isinstance(v, dict):
            return {k: swap(x) for k, x in v.items()}
        if isinstance(v, list):
            return [swap(x) for x in v]
        return v

    text = render(swap(doc))
    for n, d in enumerate(deeps):
        inner = render(d.inner) if not isinstance(d.inner, str) else json.dumps(d.inner)
        text = text.replace(json.dumps(f"@@DEEP{n}@@"), "[" * d.depth + inner + "]" * d.depth, 1)
    return text


def to_json(doc):
    """JSON text of ``doc`` as Python writes it (NaN and Infinity literals included, non-ASCII as it is)."""
    return _with_deep(doc, lambda d: json.dumps(d, indent=1, ensure_ascii=False))


def encode(text):
    """UTF-8 bytes of ``text``; a lone surrogate (from STRINGS) becomes the invalid bytes it stands for."""
    return text.encode("utf-8", "surrogatepass")


_BARE = re.compile(r"[A-Za-z0-9_-]+")


def _toml_key(key):
    return key if isinstance(key, str) and _BARE.fullmatch(key) else json.dumps(str(key))


def _toml_value(v):
    if v is None:
        return "null"  # TOML has none: a syntax error, as a careless edit would make
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return json.dumps(str(v))


def _render_toml(doc):
    if not isinstance(doc, dict):
        return f"value = {_toml_value(doc)}\n"
    lines, tables = [], []
    for k, v in doc.items():
        if isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            tables.append((k, v))
        else:
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
    for k, items in tables:
        for item in items:
            lines.append(f"\n[[{_toml_key(k)}]]")
            lines.extend(f"{_toml_key(a)} = {_toml_value(b)}" for a, b in item.items())
    return "\n".join(lines) + "\n"


def to_toml(doc):
    """TOML text of ``doc``: scalars and arrays first, arrays of tables as ``[[name]]`` blocks."""
    return _with_deep(doc, _render_toml)


# --- OpenCV YAML -------------------------------------------------------------------------------------------------

YAML_VALUES = ["-1", "0", "1e400", ".Nan", ".Inf", "-.Inf", "abc", '"x"', "99999999999999999999999", "3.5", "-3",
               "[ 1, 2 ]", "{ a: 1 }", "!!opencv-matrix", "", "'", '"unterminated', "1e308", "1e12", "-1e6",
               "2147483648", "[", "&a 1", "*a", "|", "!!binary x", "0x10", "[ " + "[" * 500, "d", "2f", "u"]
YAML_KEYS = ["rows", "cols", "colz", "dt", "data", "camera_matrix", "distortion_coefficients", "image_width",
             "image_height", "format", "version", "board", "legacy", "kind", "x", '"quoted key"', "calibrated"]
_YAML_LINE = re.compile(r"^(\s*)([^:#]+?)(\s*:\s*)(.*)$")


def mutate_yaml(text, rnd, *, max_changes=3):
    """``text`` (OpenCV FileStorage YAML) with 1 to ``max_changes`` line-level changes."""
    lines = text.split("\n")
    for _ in range(1 + rnd.randrange(max_changes)):
        if not lines:
            lines = [""]
        i = rnd.randrange(len(lines))
        m = _YAML_LINE.match(lines[i])
        op = rnd.randrange(11)
        if op == 0:
            del lines[i]
        elif op == 1:
            lines.insert(i, lines[rnd.randrange(len(lines))])
        elif op == 2 and m:  # a key renamed
            lines[i] = m.group(1) + rnd.choice(YAML_KEYS) + m.group(3) + m.group(4)
        elif op in (3, 4) and m:  # a value replaced
            lines[i] = m.group(1) + m.group(2) + m.group(3) + rnd.choice(YAML_VALUES)
        elif op == 5:  # indentation broken
            stripped = lines[i].lstrip(" ")
            lines[i] = " " * rnd.choice([0, 1, 2, 5, 8]) + ("\t" if rnd.random() < 0.2 else "") + stripped
        elif op == 6 and "[" in text:  # a data list cut or grown
            j = next((k for k, line in enumerate(lines) if "data:" in line), i)
            items = lines[j].split(",")
            if len(items) > 1 and rnd.random() < 0.5:
                del items[rnd.randrange(len(items) - 1)]
            else:
                items.insert(rnd.randrange(len(items)), " " + rnd.choice(YAML_VALUES[:12]))
            lines[j] = ",".join(items)
        elif op == 7:  # the closing bracket lost
            j = next((k for k, line in enumerate(lines) if "]" in line), i)
            lines[j] = lines[j].replace("]", "", 1)
        elif op == 8:  # a line added
            lines.insert(i, " " * rnd.choice([0, 3, 6]) + rnd.choice(YAML_KEYS) + ": " + rnd.choice(YAML_VALUES))
        elif op == 9:  # truncated at a line
            lines = lines[:i]
        else:  # a whole matrix header changed
            j = next((k for k, line in enumerate(lines) if "dt:" in line), i)
            lines[j] = re.sub(r"dt:.*", "dt: " + rnd.choice(["d", "f", "i", "u", "2f", "x", "", "dd", "64d", "9d"]),
                              lines[j])
    return "\n".join(lines)


# --- bytes -------------------------------------------------------------------------------------------------------

def mutate_bytes(data, rnd, *, max_changes=4):
    """``data`` with 1 to ``max_changes`` byte-level changes."""
    b = bytearray(data)
    for _ in range(1 + rnd.randrange(max_changes)):
        n = len(b)
        op = rnd.randrange(8)
        pos = rnd.randrange(n + 1)
        if op == 0 and n:
            b[min(pos, n - 1)] ^= 1 << rnd.randrange(8)
        elif op == 1 and n:
            b[min(pos, n - 1)] = rnd.randrange(256)
        elif op == 2:
            b[pos:pos] = bytes(rnd.randrange(256) for _ in range(1 + rnd.randrange(16)))
        elif op == 3 and n:
            del b[pos:pos + 1 + rnd.randrange(64)]
        elif op == 4:
            del b[pos:]
        elif op == 5:
            b[pos:pos] = rnd.choice(NON_UTF8)
        elif op == 6 and n:
            start = rnd.randrange(n)
            b[pos:pos] = b[start:start + 1 + rnd.randrange(200)]
        else:
            b[pos:pos] = rnd.choice(TOKENS) * (1 + rnd.randrange(3) if rnd.random() < 0.8 else 3000)
    return bytes(b)
