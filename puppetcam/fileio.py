"""Atomic file saves: write a temporary file in the same folder, flush and fsync, then ``os.replace``.

A reader (or a crash) sees either the old file or the complete new one, never half a file.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def _mode_for(path):
    """The permissions a plain open() would give: the existing file's, else 0o666 less the umask (mkstemp makes
    its files private, 0o600, which would leave saved projects unreadable to others)."""
    try:
        return os.stat(path).st_mode & 0o7777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def atomic_write_bytes(path, data):
    """Replace ``path`` with ``data`` atomically; the folder must exist."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise OSError(f"{path}: folder {folder} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fchmod(fh.fileno(), _mode_for(path))
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    try:  # make the rename itself durable
        dir_fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dir_fd)
    except OSError:
        pass  # some filesystems cannot fsync a folder; the file itself is already durable
    finally:
        os.close(dir_fd)


def atomic_write_text(path, text):
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path, document):
    """Save ``document`` as indented UTF-8 JSON, atomically."""
    atomic_write_text(path, json.dumps(document, indent=2, allow_nan=False) + "\n")


def read_json(path, *, what="file"):
    """Parse a JSON file; FileFormatError names the file, and the line when the JSON is broken."""
    from . import FileFormatError  # the package's error type; fileio is imported by everything below it

    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FileFormatError(path, "", f"no such {what}") from None
    except IsADirectoryError:
        raise FileFormatError(path, "", f"is a folder, not a {what}") from None
    except UnicodeDecodeError:
        raise FileFormatError(path, "", "not a text file (UTF-8)") from None
    except json.JSONDecodeError as exc:
        raise FileFormatError(path, f"line {exc.lineno}", f"not valid JSON: {exc.msg}") from None


def read_versioned_json(path, fmt, version, *, what="file"):
    """A JSON object whose ``format`` is ``fmt`` and whose ``version`` this puppetcam reads (``version``)."""
    from . import FileFormatError

    doc = read_json(path, what=what)
    if not isinstance(doc, dict) or doc.get("format") != fmt:
        got = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise FileFormatError(path, "format", f"expected {fmt!r}, got {got!r}")
    got = doc.get("version")
    if got != version:
        newer = " (written by a newer puppetcam: upgrade)" if isinstance(got, int) and got > version else ""
        raise FileFormatError(path, "version", f"unsupported version {got!r}; this puppetcam reads version "
                                               f"{version}{newer}")
    return doc


def require_field(path, mapping, key, kinds=object, where=""):
    """``mapping[key]``, or FileFormatError naming the file and the field when it is missing or not of ``kinds``
    (a bool never passes for a number). ``where`` prefixes the field name, e.g. ``"cameras[1]."``."""
    from . import FileFormatError

    field = f"{where}{key}"
    if key not in mapping:
        raise FileFormatError(path, field, "missing")
    value = mapping[key]
    if kinds is not object and (isinstance(value, bool) or not isinstance(value, kinds)):
        raise FileFormatError(path, field, f"expected {getattr(kinds, '__name__', kinds)}, got {value!r:.60}")
    return value
