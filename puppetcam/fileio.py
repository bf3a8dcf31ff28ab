"""Reading and writing puppetcam's files safely.

Writing: atomic saves. A temporary file in the same folder is written, flushed and fsynced, then renamed over
the target with ``os.replace``, so a reader (or a crash) sees either the old file or the complete new one.
Temporary files that a killed save left behind are removed by the next save of the same file
(:func:`clean_stale_temp_files`). Errors name the user's path, never the temporary file.

Reading: every reader goes through one layer, so that a file from outside can only end in a value or in one
:class:`puppetcam.FileFormatError` (path, field, problem):

- :func:`read_bytes` reads at most a size limit (and only regular files: a FIFO would block), :func:`read_text`
  decodes UTF-8 with an error naming the line;
- :func:`parse_json` / :func:`read_json` refuse nesting deeper than a limit (checked before ``json.loads``,
  which recurses), integers beyond 64 bits, numbers that overflow a float, ``NaN``/``Infinity`` and keys given
  twice; :func:`read_toml` does the same for TOML (whose ``inf``/``nan`` and big integers the field checks refuse);
- :class:`puppetcam.fields.FieldReader` checks each field's type, range and finiteness (import it from there).
"""

from __future__ import annotations

import json
import os
import re
import stat
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

from . import FileFormatError
from .fields import FieldReader

try:
    import fcntl
except ImportError:  # not on Windows: stale temporary files are then judged by age and pid alone
    fcntl = None

MAX_BYTES = 64 * 2**20  # default size limit of a file read; readers of small formats pass a lower one
MAX_DEPTH = 64  # nesting limit of JSON/TOML arrays and objects; puppetcam's own files nest at most 8 deep
MAX_INT = 2**63  # integers are refused from this magnitude on (every integer puppetcam stores fits in 64 bits)
STALE_AFTER_S = 60.0  # an unlocked temporary file of a live process is left alone this long


# --- writing -----------------------------------------------------------------------------------------------------

def _umask():
    try:  # Linux tells it without changing it (os.umask would, for every thread, for a moment)
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    umask = os.umask(0)
    os.umask(umask)
    return umask


def _mode_for(path):
    """The permissions a plain open() would give: the existing file's, else 0o666 less the umask (mkstemp makes
    its files private, 0o600, which would leave saved projects unreadable to others)."""
    try:
        return os.stat(path).st_mode & 0o7777
    except OSError:
        return 0o666 & ~_umask()


def _naming(exc, path):
    """``exc`` (an OSError) with a message that names ``path``, the file the user asked for."""
    text = exc.strerror or str(exc)
    try:
        named = type(exc)(f"{path}: cannot save: {text}")
    except Exception:  # an OSError subclass with its own constructor
        named = OSError(f"{path}: cannot save: {text}")
    named.errno = exc.errno  # (strerror and filename left unset: they would replace the message)
    return named


def _temp_name_pattern(name):
    # .NAME.PID.XXXXXXXX.tmp as atomic_write_bytes makes them (mkstemp's 8 characters); .NAME.XXXXXXXX.tmp was
    # the form before the pid was added
    return re.compile(r"\." + re.escape(name) + r"\.(?:(\d{1,10})\.)?[a-z0-9_]{8}\.tmp\Z")


def process_alive(pid):
    """Whether process ``pid`` runs on this machine (another user's counts as running): a stale file or folder
    of a killed run is one whose process is gone."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return pid > 0  # another user's process: alive
    return True


def _remove_if_abandoned(tmp, pid, now):
    try:
        fd = os.open(tmp, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0))  # never through a link
    except OSError:
        return False
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            return False
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                return False  # a save in progress holds its lock
        young = now - st.st_mtime < STALE_AFTER_S
        if young and (pid is None or process_alive(int(pid))):
            return False  # a live writer between creating and locking (or renaming) it
        os.unlink(tmp)
        return True
    except OSError:
        return False
    finally:
        os.close(fd)


def clean_stale_temp_files(path):
    """Remove the temporary files that interrupted saves of ``path`` left beside it; returns the removed paths.

    Only names of the exact form :func:`atomic_write_bytes` uses for this target (``.NAME.PID.XXXXXXXX.tmp``,
    or ``.NAME.XXXXXXXX.tmp`` of older versions) are considered, regular files only, never through a link. A
    save holds an exclusive lock on its temporary file while writing it, so a file whose lock can be taken was
    left by a save that died; it is removed when its writer's pid is gone, or when it is older than
    ``STALE_AFTER_S`` (a live pid may be a reused one). Two processes saving one file at once therefore never
    remove each other's file. Called by every save; openers may call it too. Never raises.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    pattern = _temp_name_pattern(path.name)
    removed, now = [], time.time()
    try:
        with os.scandir(folder) as entries:
            candidates = [(e.path, m.group(1)) for e in entries if (m := pattern.match(e.name))]
    except OSError:
        return removed
    for tmp, pid in candidates:
        if _remove_if_abandoned(tmp, pid, now):
            removed.append(Path(tmp))
    return removed


def atomic_write_bytes(path, data):
    """Replace ``path`` with ``data`` atomically; the folder must exist. An OSError names ``path``."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise OSError(f"{path}: folder {folder} does not exist")
    clean_stale_temp_files(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise _naming(exc, path) from exc
    try:
        if fcntl is not None:
            fcntl.flock(fd, fcntl.LOCK_EX)  # tells clean_stale_temp_files of other saves that this one is alive
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fchmod(fh.fileno(), _mode_for(path))
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError):
            raise _naming(exc, path) from exc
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
    """Save ``document`` as indented UTF-8 JSON, atomically (NaN and infinities are refused: write None)."""
    atomic_write_text(path, json.dumps(document, indent=2, allow_nan=False) + "\n")


# --- reading -----------------------------------------------------------------------------------------------------

def _size(n):
    return f"{n / 2**20:.3g} MiB" if n >= 2**20 else f"{n / 2**10:.3g} KiB" if n >= 2**10 else f"{n} bytes"


def read_bytes(path, *, what="file", max_bytes=MAX_BYTES):
    """The bytes of ``path``; FileFormatError when it is missing, not a regular file, unreadable or larger than
    ``max_bytes`` (the message names the limit)."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise FileFormatError(path, "", f"no such {what}") from None
    except IsADirectoryError:
        raise FileFormatError(path, "", f"is a folder, not a {what}") from None
    except OSError as exc:
        raise FileFormatError(path, "", f"cannot be read ({exc.strerror or exc})") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise FileFormatError(path, "", f"is a folder, not a {what}")
        if not stat.S_ISREG(st.st_mode):
            raise FileFormatError(path, "", f"is not a regular file (a device or pipe), not a {what}")
        too_big = FileFormatError(path, "", f"is {_size(st.st_size)}, more than the {_size(max_bytes)} a {what} "
                                            f"may be")
        if st.st_size > max_bytes:
            raise too_big
        with os.fdopen(fd, "rb", closefd=False) as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise FileFormatError(path, "", f"cannot be read ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    if len(data) > max_bytes:  # it grew while being read
        raise too_big
    return data


def decode_text(data, path, *, what="file"):
    """UTF-8 ``data`` as text (a leading byte-order mark dropped); FileFormatError naming the line otherwise."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise FileFormatError(path, f"line {line}", f"not UTF-8 text (byte 0x{data[exc.start]:02x}): not a "
                                                    f"{what}?") from None
    return text[1:] if text.startswith("\ufeff") else text


def read_text(path, *, what="file", max_bytes=MAX_BYTES):
    return decode_text(read_bytes(path, what=what, max_bytes=max_bytes), path, what=what)


# strings (which may hold brackets) are taken out before brackets are counted; JSON strings hold no newline
_JSON_STRINGS = re.compile(r'"(?:[^"\\\n]|\\.)*"')
_TOML_SKIPPED = re.compile(r'"""[\s\S]*?"""|\'\'\'[\s\S]*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*')


def check_depth(text, path, *, max_depth=MAX_DEPTH, toml=False):
    """FileFormatError (naming the line) when ``[``/``{`` nest deeper than ``max_depth`` in ``text``."""
    if text.count("[") + text.count("{") <= max_depth:
        return
    if toml:
        bare = _TOML_SKIPPED.sub(lambda m: "\n" * m.group().count("\n"), text)
    else:
        bare = _JSON_STRINGS.sub("", text)
    code = np.frombuffer(bare.encode("utf-8"), dtype=np.uint8)
    step = np.isin(code, (0x5B, 0x7B)).astype(np.int32) - np.isin(code, (0x5D, 0x7D))
    depth = np.cumsum(step)
    if depth.size and depth.max() > max_depth:
        at = int(np.argmax(depth > max_depth))
        line = bare.encode("utf-8")[:at].count(b"\n") + 1
        raise FileFormatError(path, f"line {line}", f"nested more than {max_depth} deep")


class _Refused(Exception):
    def __init__(self, literal, problem):
        super().__init__(problem)
        self.literal, self.problem = literal, problem


def _clip(text, n=24):
    return text if len(text) <= n else text[:n - 1] + "\u2026"


def _json_int(literal):
    digits = len(literal) - literal.startswith("-")
    if digits > 19 or abs(int(literal)) >= MAX_INT:
        raise _Refused(literal, f"the integer {_clip(literal)} is too large (at most 2**63)")
    return int(literal)


def _json_float(literal):
    value = float(literal)
    if value in (float("inf"), float("-inf")):
        raise _Refused(literal, f"the number {_clip(literal)} is too large for a float")
    return value


def _json_constant(name):
    raise _Refused(name, f"{name} is not a number (write null for a missing value)")


def _json_object(pairs):
    doc = dict(pairs)
    if len(doc) != len(pairs):
        seen = set()
        for key, _ in pairs:
            if key in seen:
                raise _Refused(json.dumps(key), f"the key {_clip(repr(key), 40)} appears twice in one object")
            seen.add(key)
    return doc


def _line_of(text, literal):
    at = text.find(literal)
    return "" if at < 0 else f"line {text.count(chr(10), 0, at) + 1}"


def parse_json(text, path, *, max_depth=MAX_DEPTH):
    """Parse JSON ``text`` read from ``path`` strictly (see the module docstring); FileFormatError names the line."""
    if not text.strip():
        raise FileFormatError(path, "", "the file is empty")
    check_depth(text, path, max_depth=max_depth)
    try:
        return json.loads(text, parse_int=_json_int, parse_float=_json_float, parse_constant=_json_constant,
                          object_pairs_hook=_json_object)
    except _Refused as exc:
        raise FileFormatError(path, _line_of(text, exc.literal), exc.problem) from None
    except json.JSONDecodeError as exc:
        where = f"line {exc.lineno} column {exc.colno}"
        if exc.pos >= len(text.rstrip()):
            raise FileFormatError(path, f"line {exc.lineno}", f"the file ends early at {where}: truncated (an "
                                                              f"interrupted copy?)") from None
        raise FileFormatError(path, f"line {exc.lineno}", f"not valid JSON at {where}: {exc.msg}") from None
    except RecursionError:  # the depth check should have refused it first
        raise FileFormatError(path, "", "nested too deeply") from None


def read_json(path, *, what="file", max_bytes=MAX_BYTES, max_depth=MAX_DEPTH):
    """Read and parse a JSON file (size limit, UTF-8, depth and number checks); FileFormatError names the file,
    and the line when the JSON is broken."""
    return parse_json(read_text(path, what=what, max_bytes=max_bytes), path, max_depth=max_depth)


def read_versioned_json(path, fmt, version, *, what="file", max_bytes=MAX_BYTES):
    """A JSON object whose ``format`` is ``fmt`` and whose ``version`` this puppetcam reads (``version``: one
    number or a tuple of them)."""
    doc = read_json(path, what=what, max_bytes=max_bytes)
    FieldReader(path).header(doc, fmt, version)
    return doc


_TOML_LINE = re.compile(r"\s*\(at line (\d+), column (\d+)\)\s*$")


def read_toml(path, *, what="file", max_bytes=MAX_BYTES, max_depth=MAX_DEPTH):
    """Read and parse a TOML file (size limit, UTF-8, depth); FileFormatError names the file and the line.
    TOML's own ``inf``, ``nan`` and integers of any size pass: the field checks refuse them where they matter."""
    text = read_text(path, what=what, max_bytes=max_bytes)
    check_depth(text, path, max_depth=max_depth, toml=True)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        message = str(exc)
        m = _TOML_LINE.search(message)
        if m:
            raise FileFormatError(path, f"line {m.group(1)}", f"not valid TOML: {message[:m.start()]} (column "
                                                              f"{m.group(2)})") from None
        raise FileFormatError(path, "", f"not valid TOML: {message}") from None
    except ValueError as exc:  # an integer longer than Python converts (4300 digits)
        raise FileFormatError(path, "", f"not valid TOML: {exc}") from None
    except RecursionError:
        raise FileFormatError(path, "", "nested too deeply") from None
