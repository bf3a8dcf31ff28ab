"""The publisher: puppetcam's end of the pose stream, a TCP server on localhost that never slows the solver.

The solver's thread calls :meth:`Publisher.publish_frame` / :meth:`Publisher.publish_key`; each only appends a
reference to the (immutable) fit or key to a bounded queue and wakes the sender thread (22 us median on the
shared build machine, ``puppetcam bench stream``).
The sender thread turns them into messages (:mod:`puppetcam.stream.protocol`) and writes them to every connected
listener with non-blocking sends. Nothing the listeners do (not reading, reading slowly, vanishing) reaches the
solver:

* the queue between the solver and the sender holds :data:`QUEUE_FRAMES` frames; when the sender falls behind,
  the oldest frame is dropped (counted in ``dropped_frames``);
* each listener has its own backlog of at most ``client_buffer_bytes``; a listener that reads too slowly loses
  its oldest poses (``dropped_poses``), never a hello or a key; one that has stopped reading with keys still
  waiting beyond the limit is disconnected (logged), and gets the hello again when it reconnects.
"""

from __future__ import annotations

import collections
import errno
import itertools
import logging
import os
import select
import socket
import threading
import time
from dataclasses import dataclass

from ..model.kinematics import Skeleton
from ..model.puppet import Puppet
from . import protocol

log = logging.getLogger(__name__)

QUEUE_FRAMES = 64  # about a second at 60 poses/s between the solver and the sender thread
CLIENT_BUFFER_BYTES = 1 << 20  # per listener: some 300 poses of the bundled puppet
MAX_CLIENTS = 16
SOCKET_SEND_BYTES = 128 * 1024
RETRY_S = 0.002  # a listener's socket was full: try it again this soon
IDLE_S = 0.05  # with nothing to send, look for new listeners and leavers this often


def parse_address(text, *, default_host="127.0.0.1"):
    """``"PORT"`` or ``"HOST:PORT"`` -> (host, port); ValueError saying the form otherwise."""
    text = str(text).strip()
    host, sep, port = text.rpartition(":")
    host = host if sep else default_host
    try:
        value = int(port)
    except ValueError:
        value = -1
    if not 0 <= value <= 65535 or not host:
        raise ValueError(f"the stream address must be PORT or HOST:PORT (such as 9350 or 127.0.0.1:9350), "
                         f"got {text!r}")
    return host.strip("[]"), value


@dataclass(frozen=True)
class StreamStats:
    """Counters of a publisher. published : frames handed to it; sent_poses : pose messages written (all
    listeners together); keys_published / sent_keys; dropped_frames : frames the sender thread never got to
    (it fell behind the solver); dropped_poses : poses dropped from slow listeners' backlogs; clients : listeners
    connected now; connections : listeners ever connected; disconnected_slow : listeners dropped for not reading
    with keys waiting; encode_s : the sender thread's total time building and encoding messages."""

    published: int
    sent_poses: int
    keys_published: int
    sent_keys: int
    dropped_frames: int
    dropped_poses: int
    clients: int
    connections: int
    disconnected_slow: int
    encode_s: float


class _Client:
    def __init__(self, sock, address):
        self.sock = sock
        self.address = address
        self.backlog = collections.deque()  # (kind, bytes)
        self.backlog_bytes = 0
        self.partial = b""  # the unsent rest of a message already begun: sent whole, never dropped


class Publisher:
    """The pose stream's server. Use as a context manager, or :meth:`start` and :meth:`close`.

    Parameters
    ----------
    puppet : Puppet
        Its skeleton goes in the hello every listener gets first.
    host, port : where to listen; port 0 picks a free one (:attr:`address` says which). Default 127.0.0.1:9350.
    world : a :class:`puppetcam.project.WorldFrame` or None (the reference camera's frame turned y-up); settable.
    camera_ids : the cameras' ids in order, to find the world's reference camera; settable.
    client_buffer_bytes : each listener's backlog limit (see the module docstring).

    Examples
    --------
    >>> import puppetcam
    >>> from puppetcam.stream import Publisher
    >>> with Publisher(puppetcam.default_puppet(), port=0) as pub:
    ...     host, port = pub.address            # a listener connects here and gets the hello
    ...     pub.publish_frame(fit)              # doctest: +SKIP
    """

    def __init__(self, puppet: Puppet, *, host: str = "127.0.0.1", port: int = protocol.DEFAULT_PORT, world=None,
                 camera_ids=(), client_buffer_bytes: int = CLIENT_BUFFER_BYTES, source: str = ""):
        if not isinstance(puppet, Puppet):
            raise ValueError(f"puppet must be a Puppet, got {type(puppet).__name__}")
        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise ValueError(f"port must be an integer in 0..65535, got {port!r}")
        if not client_buffer_bytes >= 4096:
            raise ValueError(f"client_buffer_bytes must be at least 4096, got {client_buffer_bytes!r}")
        self.puppet = puppet
        self.host, self.port = host, port
        self.world = world
        self.camera_ids = tuple(camera_ids)
        self.client_buffer_bytes = int(client_buffer_bytes)
        self.source = source
        self._skeleton = Skeleton(puppet)
        self._frames = collections.deque(maxlen=QUEUE_FRAMES)  # full: appending drops the oldest
        self._keys = collections.deque()  # keys are never dropped on the way to the sender thread
        self._seq = itertools.count()
        # the sender sleeps on a plain lock held "down" and a publish lets it up: a lock's release is one C call
        # (11 us on this machine after the solver's pause, against 43 us for an Event's set and 40 us for a byte
        # through a socket pair, both of which let the woken sender run first)
        self._wake_lock = threading.Lock()
        self._wake_lock.acquire()
        self._stop = threading.Event()
        self._thread = None
        self._server = None
        self._clients = {}
        self._hello = b""
        self._n = dict(published=0, sent_poses=0, keys_published=0, sent_keys=0, dropped_frames=0, dropped_poses=0,
                       connections=0, disconnected_slow=0)
        self._encode_s = 0.0

    # --- life -------------------------------------------------------------------------------------------------
    def start(self):
        """Listen; OSError with a clear message when the port is taken or the address is not this machine's."""
        if self._thread is not None:
            return self
        server = socket.socket(socket.AF_INET6 if ":" in self.host else socket.AF_INET, socket.SOCK_STREAM)
        # (SO_REUSEADDR lets a restarted puppetcam take the port at once; a port another program listens on
        # is still refused)
        server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            server.bind((self.host, self.port))
        except OSError as exc:
            server.close()
            if exc.errno == errno.EADDRINUSE:
                raise OSError(exc.errno, f"cannot stream on {self.host}:{self.port}: the port is in use (another "
                                         f"puppetcam streaming, or another program): give another port, such as "
                                         f"--stream {self.port + 1}, and the same port in the Blender add-on") \
                    from None
            raise OSError(exc.errno, f"cannot stream on {self.host}:{self.port}: {exc.strerror}") from None
        server.listen(MAX_CLIENTS)
        server.setblocking(False)
        self._server = server
        self.port = server.getsockname()[1]
        session = f"{os.getpid():x}-{time.time_ns():x}"
        self._hello = protocol.encode(protocol.hello_message(self.puppet, session=session, source=self.source))
        self._thread = threading.Thread(target=self._run, name="puppetcam-stream", daemon=True)
        self._thread.start()
        log.info("streaming poses on %s:%d", self.host, self.port)
        return self

    @property
    def address(self):
        return self.host, self.port

    def close(self, timeout_s: float = 2.0):
        """Send what is queued (for up to ``timeout_s``), a bye, and stop listening."""
        if self._thread is None:
            return
        self._stop.set()
        self._wake()
        self._thread.join(timeout_s)
        self._thread = None

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.close()

    # --- the solver's side: never blocks -----------------------------------------------------------------------
    def publish_frame(self, fit, *, stamp: float | None = None):
        """Queue a solved frame (a :class:`puppetcam.pipeline.FrameFit`, failed ones too). ``stamp``: when it was
        solved, ``time.time()`` seconds (default: now)."""
        stamp = time.time() if stamp is None else stamp
        self._n["published"] += 1
        if len(self._frames) == QUEUE_FRAMES:
            self._n["dropped_frames"] += 1
        self._frames.append((next(self._seq), stamp, fit))
        self._wake()

    def publish_pose(self, R_local, R_world_from_root, t_world_from_root, *, time_s: float, frame: int | None = None,
                     rms_px: float = float("nan"), stamp: float | None = None):
        """Queue a pose that is not a solver's fit (a timeline played back, a test): R_local (N, 3, 3) rotations
        relative to rest, R_world_from_root (3, 3), t_world_from_root (3,) metres, ``time_s`` its time."""
        stamp = time.time() if stamp is None else stamp
        self._n["published"] += 1
        if len(self._frames) == QUEUE_FRAMES:
            self._n["dropped_frames"] += 1
        self._frames.append((next(self._seq), stamp, protocol.PlainPose(R_local, R_world_from_root, t_world_from_root,
                                                                        time_s, frame, rms_px)))
        self._wake()

    def publish_key(self, key, *, stamp: float | None = None):
        """Queue a key event (a :class:`puppetcam.timeline.Keyframe` just made); keys are never dropped before
        they reach the listeners' backlogs."""
        stamp = time.time() if stamp is None else stamp
        self._n["keys_published"] += 1
        self._keys.append((next(self._seq), stamp, key))
        self._wake()

    def _wake(self):
        try:
            self._wake_lock.release()
        except RuntimeError:
            pass  # up already: the sender has a wake-up waiting

    @property
    def stats(self) -> StreamStats:
        return StreamStats(clients=len(self._clients), encode_s=self._encode_s, **self._n)

    def wait_for_clients(self, n: int = 1, timeout_s: float = 10.0) -> bool:
        """Wait until ``n`` listeners are connected (True) or ``timeout_s`` passed (False)."""
        deadline = time.monotonic() + timeout_s
        while len(self._clients) < n:
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.01)
        return True

    # --- the sender thread -------------------------------------------------------------------------------------
    def _run(self):
        try:
            while not self._stop.is_set():
                writing = any(c.partial or c.backlog for c in self._clients.values())
                # a listener's socket full: try again soon; else sleep until a frame comes (or look for new
                # listeners and leavers every IDLE_S)
                self._wake_lock.acquire(timeout=RETRY_S if writing else IDLE_S)  # (down again either way)
                self._poll_sockets()
                self._pump()
                self._flush()
            self._pump()
            self._broadcast("bye", protocol.encode(protocol.bye_message("puppetcam stopped streaming")))
            deadline = time.monotonic() + 1.0
            while any(c.partial or c.backlog for c in self._clients.values()) and time.monotonic() < deadline:
                self._flush()
                time.sleep(0.002)
        finally:
            for c in list(self._clients.values()):
                self._drop(c)
            self._server.close()

    def _poll_sockets(self):
        """New listeners, and listeners that left (readable: they send nothing we use, so EOF or junk)."""
        socks = [self._server] + [c.sock for c in self._clients.values()]
        try:
            readable, _, _ = select.select(socks, [], [], 0)
        except (OSError, ValueError):
            return
        for sock in readable:
            if sock is self._server:
                self._accept()
            else:
                client = self._clients.get(sock.fileno())
                if client is not None:
                    self._read(client)

    def _accept(self):
        try:
            sock, address = self._server.accept()
        except (BlockingIOError, OSError):
            return
        if len(self._clients) >= MAX_CLIENTS:
            log.warning("stream: refused a listener from %s: already %d connected", address, MAX_CLIENTS)
            sock.close()
            return
        sock.setblocking(False)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)  # a pose goes out now, not with the next one
        # the kernel's own buffer stays small (Linux grows it to megabytes), so a listener that does not read
        # shows in its backlog here within some 100 poses, where poses can be dropped and keys kept
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SOCKET_SEND_BYTES)
        client = _Client(sock, address)
        client.backlog.append(("hello", self._hello))
        client.backlog_bytes = len(self._hello)
        self._clients[sock.fileno()] = client
        self._n["connections"] += 1
        log.info("stream: listener connected from %s", address)

    def _read(self, client):
        """Listeners send nothing we use: read and discard; an empty read is the listener leaving."""
        try:
            data = client.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            data = b""
        if not data:
            log.info("stream: listener %s left", client.address)
            self._drop(client)

    def _drop(self, client):
        self._clients.pop(client.sock.fileno(), None)
        client.sock.close()

    def _pump(self):
        """Turn the queued frames and keys into messages, in the order of their sequence numbers."""
        while True:
            try:
                frame = self._frames.popleft()  # (the solver's thread may drop the oldest meanwhile: pop, then look)
            except IndexError:
                frame = None
            while self._keys and (frame is None or self._keys[0][0] < frame[0]):
                self._send_one("key", *self._keys.popleft())
            if frame is None:
                return
            self._send_one("pose", *frame)

    def _send_one(self, kind, seq, stamp, value):
        if not self._clients:
            return  # nobody listens: nothing to build
        t0 = time.perf_counter()
        if kind == "key":
            msg = protocol.key_message(self._skeleton, seq, stamp, value)
        else:
            msg = protocol.frame_message(self._skeleton, seq, stamp, value, **self._placement()) \
                if not isinstance(value, protocol.PlainPose) else protocol.plain_pose_message(self._skeleton, seq,
                                                                                              stamp, value)
        data = protocol.encode(msg)
        self._encode_s += time.perf_counter() - t0
        self._broadcast(kind, data)

    def _placement(self):
        world = self.world
        if world is None:
            return {}
        ref = self.camera_ids.index(world.reference_camera) if world.reference_camera in self.camera_ids else 0
        return {"reference_camera": ref, "R_world_from_cam": world.R_world_from_cam,
                "t_world_from_cam": world.t_world_from_cam}

    def _broadcast(self, kind, data):
        for client in self._clients.values():
            client.backlog.append((kind, data))
            client.backlog_bytes += len(data)
            # a slow listener loses its oldest poses; hellos and keys stay
            while client.backlog_bytes > self.client_buffer_bytes:
                i = next((k for k, (what, _) in enumerate(client.backlog) if what == "pose"), None)
                if i is None:
                    break
                _, old = client.backlog[i]
                del client.backlog[i]
                client.backlog_bytes -= len(old)
                self._n["dropped_poses"] += 1

    def _flush(self):
        for client in list(self._clients.values()):
            try:
                while client.partial or client.backlog:
                    if not client.partial:
                        kind, client.partial = client.backlog.popleft()
                        client.backlog_bytes -= len(client.partial)
                        self._n["sent_keys" if kind == "key" else "sent_poses"] += kind in ("key", "pose")
                    n = client.sock.send(client.partial)
                    client.partial = client.partial[n:]
            except (BlockingIOError, InterruptedError):
                pass
            except OSError as exc:
                log.info("stream: listener %s gone (%s)", client.address, exc)
                self._drop(client)
                continue
            if client.backlog_bytes > self.client_buffer_bytes:  # only keys left and it still does not read
                log.warning("stream: listener %s stopped reading with %d keys waiting: disconnected (it gets the "
                            "hello again when it reconnects; the keys are in puppetcam's timeline)",
                            client.address, len(client.backlog))
                self._n["disconnected_slow"] += 1
                self._drop(client)
