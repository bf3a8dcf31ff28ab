"""A reference client of the puppetcam pose stream (docs/stream.md): standard library only, no numpy, no puppetcam.

The Blender add-on vendors this very file (``puppetcam blender-addon`` copies it into the zip as
``stream_client.py``), and a client for another program can mirror it. Three parts:

* :func:`parse_message` checks one line: a JSON object of a known ``type`` with the fields of its type, of a
  protocol version this client understands. A message of a newer version raises :class:`NewerVersion`; anything
  else wrong raises :class:`ProtocolError` saying what.
* :class:`LineSplitter` cuts the byte stream into lines, skipping (and counting) a line longer than
  :data:`MAX_LINE_BYTES`.
* :class:`StreamClient` connects on a thread of its own, reconnects whenever the stream stops, and hands the
  caller's thread the messages (:meth:`StreamClient.poll`): every hello and key in order, only the newest pose.
"""

from __future__ import annotations

import json
import math
import socket
import threading
import time

PROTOCOL = "puppetcam.stream"
VERSION = 1  # the newest protocol version this client understands
DEFAULT_PORT = 9350
MAX_LINE_BYTES = 1 << 20  # a pose of a 256-joint puppet is about 40 KB
MAX_JOINTS = 256
TYPES = ("hello", "pose", "key", "bye")


class ProtocolError(ValueError):
    """A message that is not a valid puppetcam stream message (it is skipped and counted)."""


class NewerVersion(ProtocolError):
    """A message of a protocol version newer than this client understands (refused: update the client)."""


def _number(value, where):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ProtocolError(f"{where} must be a finite number, got {value!r}")
    return float(value)


def _vector(value, n, where):
    if not isinstance(value, list) or len(value) != n:
        raise ProtocolError(f"{where} must be a list of {n} numbers, got {str(value)[:60]}")
    return [_number(v, f"{where}[{i}]") for i, v in enumerate(value)]


def _rows(value, n_rows, width, where):
    if not isinstance(value, list) or (n_rows is not None and len(value) != n_rows):
        expected = "a list" if n_rows is None else f"a list of {n_rows} rows"
        raise ProtocolError(f"{where} must be {expected} of {width} numbers, got "
                            f"{len(value) if isinstance(value, list) else type(value).__name__}")
    return [_vector(row, width, f"{where}[{i}]") for i, row in enumerate(value)]


def _check_hello(msg):
    puppet = msg.get("puppet")
    if not isinstance(puppet, dict):
        raise ProtocolError("hello: 'puppet' must be an object")
    joints = puppet.get("joints")
    if not isinstance(joints, list) or not 1 <= len(joints) <= MAX_JOINTS:
        raise ProtocolError(f"hello: puppet.joints must be a list of 1 to {MAX_JOINTS} joints")
    names = []
    for i, j in enumerate(joints):
        if not isinstance(j, dict) or not isinstance(j.get("name"), str) or not j["name"]:
            raise ProtocolError(f"hello: puppet.joints[{i}] needs a non-empty 'name'")
        parent = j.get("parent")
        if i == 0 and parent is not None:
            raise ProtocolError("hello: the first joint is the root: its parent must be null")
        if i > 0 and parent not in names:
            raise ProtocolError(f"hello: joint {j['name']!r}: parent {parent!r} is not a joint listed before it")
        _vector(j.get("offset_m"), 3, f"hello: joint {j['name']!r} offset_m")
        names.append(j["name"])
    if len(set(names)) != len(names):
        raise ProtocolError("hello: joint names must be unique")
    height = _number(puppet.get("height_m"), "hello: puppet.height_m")
    if not height > 0:
        raise ProtocolError(f"hello: puppet.height_m must be positive, got {height}")


def _check_pose_fields(msg, kind, n_joints):
    if not msg.get("ok", True):
        return
    _rows(msg.get("q_wxyz"), n_joints, 4, f"{kind}: q_wxyz")
    _rows(msg.get("positions_m"), n_joints, 3, f"{kind}: positions_m")
    root = msg.get("root")
    if not isinstance(root, dict):
        raise ProtocolError(f"{kind}: 'root' must be an object with q_wxyz and t_m")
    _vector(root.get("q_wxyz"), 4, f"{kind}: root.q_wxyz")
    _vector(root.get("t_m"), 3, f"{kind}: root.t_m")
    if kind == "pose" and len(msg["q_wxyz"]) != len(msg["positions_m"]):
        raise ProtocolError("pose: q_wxyz and positions_m have different joint counts")


def parse_message(line, *, n_joints=None):
    """One message from one line (bytes or str, without or with its newline).

    n_joints : the joint count of the hello received on this connection: pose and key arrays must have it.
    Returns the message as a dict. Raises NewerVersion for a newer protocol version, ProtocolError for anything
    else that is not a valid message (not UTF-8, not JSON, not an object, an unknown type, a missing or
    ill-shaped field)."""
    if isinstance(line, (bytes, bytearray)):
        try:
            line = bytes(line).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ProtocolError(f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    try:
        msg = json.loads(line)
    except ValueError as exc:
        raise ProtocolError(f"not JSON ({exc})") from None
    if not isinstance(msg, dict):
        raise ProtocolError(f"a message must be a JSON object, got {type(msg).__name__}")
    v = msg.get("v")
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise ProtocolError(f"'v' (the protocol version) must be a positive integer, got {v!r}")
    if v > VERSION:
        raise NewerVersion(f"puppetcam sends protocol version {v}; this client understands version {VERSION} "
                           "at most: update the client (the Blender add-on: puppetcam blender-addon)")
    kind = msg.get("type")
    if kind not in TYPES:
        raise ProtocolError(f"unknown message type {kind!r} (known: {', '.join(TYPES)})")
    if kind == "hello":
        if msg.get("protocol") != PROTOCOL:
            raise ProtocolError(f"hello: protocol must be {PROTOCOL!r}, got {msg.get('protocol')!r}")
        _check_hello(msg)
        return msg
    if kind == "bye":
        return msg
    seq = msg.get("seq")
    if isinstance(seq, bool) or not isinstance(seq, int) or seq < 0:
        raise ProtocolError(f"{kind}: 'seq' must be a non-negative integer, got {seq!r}")
    _number(msg.get("stamp"), f"{kind}: stamp")
    if kind == "key":
        _number(msg.get("time_s"), "key: time_s")
    _check_pose_fields(msg, kind, n_joints)
    return msg


class LineSplitter:
    """Bytes in, complete lines out. A line longer than ``max_bytes`` is dropped up to its newline and counted in
    ``oversized``; a line cut off by the end of the connection stays in ``pending`` (:meth:`reset` drops it)."""

    def __init__(self, max_bytes=MAX_LINE_BYTES):
        self.max_bytes = int(max_bytes)
        self.pending = bytearray()
        self.skipping = False
        self.oversized = 0

    def feed(self, data):
        lines = []
        start = 0
        while True:
            end = data.find(b"\n", start)
            if end < 0:
                break
            if self.skipping:
                self.skipping = False
            else:
                self.pending += data[start:end]
                lines.append(bytes(self.pending))
            self.pending.clear()
            start = end + 1
        if not self.skipping:
            self.pending += data[start:]
            if len(self.pending) > self.max_bytes:
                self.pending.clear()
                self.skipping = True
                self.oversized += 1
        return lines

    def reset(self):
        """The connection ended: a partial line is a truncated message. Returns True when one was pending."""
        cut = bool(self.pending) or self.skipping
        self.pending.clear()
        self.skipping = False
        return cut


class StreamClient:
    """Receives the stream on a daemon thread, reconnecting every ``retry_s`` while puppetcam is not there.

    The caller's thread (Blender's main thread) calls :meth:`poll` for what arrived. State for a status line:
    ``connected``, ``status`` (text), ``last_error`` (the last refused or malformed message, why), and counters
    ``received``, ``malformed``, ``refused`` (newer version), ``truncated``, ``connections``.
    """

    def __init__(self, host="127.0.0.1", port=DEFAULT_PORT, *, retry_s=0.5, timeout_s=0.5):
        self.host, self.port = host, int(port)
        self.retry_s, self.timeout_s = float(retry_s), float(timeout_s)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = None
        self._queue = []  # hello / key / bye messages in order
        self._pose = None  # the newest pose not yet polled
        self.hello = None
        self.connected = False
        self.status = "not started"
        self.last_error = ""
        self.received = self.malformed = self.refused = self.truncated = self.connections = 0
        self.poses_replaced = 0  # poses that arrived while a newer one waited: the caller only sees the newest
        self.on_message = None  # optional: called on the client's thread with every valid message (to record)

    def start(self):
        if self._thread is None or not self._thread.is_alive():
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name="puppetcam-stream-client", daemon=True)
            self._thread.start()
        return self

    def stop(self, timeout_s=2.0):
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
        self.connected = False
        self.status = "stopped"

    @property
    def running(self):
        return self._thread is not None and self._thread.is_alive()

    def poll(self):
        """What arrived since the last call: a list of messages in order, with at most one pose (the newest)
        at the end."""
        with self._lock:
            out, self._queue = self._queue, []
            if self._pose is not None:
                out.append(self._pose)
                self._pose = None
        return out

    def _error(self, text, refused=False):
        with self._lock:
            if refused:
                self.refused += 1
            else:
                self.malformed += 1
            self.last_error = text

    def _run(self):
        while not self._stop.is_set():
            try:
                sock = socket.create_connection((self.host, self.port), timeout=self.timeout_s)
            except OSError as exc:
                self.connected = False
                self.status = f"waiting for puppetcam on {self.host}:{self.port} ({exc.strerror or exc})"
                self._stop.wait(self.retry_s)
                continue
            self.connections += 1
            self.connected = True
            self.status = f"connected to {self.host}:{self.port}"
            try:
                self._read(sock)
            finally:
                sock.close()
                self.connected = False
            if not self._stop.is_set():
                self.status = f"puppetcam stopped streaming; waiting for it on {self.host}:{self.port}"
                self._stop.wait(self.retry_s)

    def _read(self, sock):
        splitter = LineSplitter()
        n_joints = None
        sock.settimeout(self.timeout_s)
        while not self._stop.is_set():
            try:
                data = sock.recv(65536)
            except socket.timeout:
                continue
            except OSError as exc:
                self.status = f"connection lost ({exc})"
                data = b""
            if not data:
                if splitter.reset():
                    with self._lock:
                        self.truncated += 1
                    self._error("a message was cut off when the connection ended")
                return
            before = splitter.oversized
            lines = splitter.feed(data)
            if splitter.oversized != before:
                self._error(f"a message longer than {splitter.max_bytes} bytes was skipped")
            for line in lines:
                if not line.strip():
                    continue
                try:
                    msg = parse_message(line, n_joints=n_joints)
                except NewerVersion as exc:
                    self._error(str(exc), refused=True)
                    continue
                except ProtocolError as exc:
                    self._error(str(exc))
                    continue
                if msg["type"] in ("pose", "key") and n_joints is None:
                    self._error(f"a {msg['type']} arrived before the hello: skipped")
                    continue
                if msg["type"] == "hello":
                    n_joints = len(msg["puppet"]["joints"])
                msg["received"] = time.time()
                if self.on_message is not None:
                    self.on_message(msg)
                with self._lock:
                    self.received += 1
                    if msg["type"] == "pose":
                        if self._pose is not None:
                            self.poses_replaced += 1
                        self._pose = msg
                    else:
                        if msg["type"] == "key":
                            self._pose = None  # older than the key, which carries its own pose
                        if msg["type"] == "hello":
                            self.hello = msg
                        self._queue.append(msg)
