"""An Origin check in front of the Foxglove SDK's WebSocket server (no ROS, no SDK here).

The SDK's server has no hook for the HTTP upgrade request, so a web page from any site could
open ``ws://127.0.0.1:8765`` in a visitor's browser and read the bench (cross-site WebSocket
hijacking; browsers do not apply the same-origin policy to WebSockets, they only send the
page's ``Origin``).  :class:`OriginGate` listens on the public address instead, reads each
connection's upgrade request, and

* refuses it with ``403 Forbidden`` when it carries an ``Origin`` that is not allowed (the page's
  own origins, plus the ones given, e.g. ``https://app.foxglove.dev`` for Foxglove's web app);
* passes it on byte for byte to the SDK server on an internal loopback port otherwise
  (a client without ``Origin`` is a program, not a web page: Foxglove's desktop app, Python).

After the request head the gate only copies bytes both ways (one thread per direction), so
the WebSocket protocol is the SDK's own.  What it cannot stop: a local *program* connecting to
the internal port directly (it is loopback-only and not advertised; watching is open to local
users anyway, docs/viewer.md).
"""
import socket
import threading

from ipb_msgs.errors import IpbError

#: Longest request head read before the connection is dropped [bytes], and how long it may take [s].
MAX_HEAD, HEAD_TIMEOUT_S = 16 * 1024, 5.0


class GateError(IpbError, ValueError):
    """A connection whose first bytes are not an HTTP request head."""


def request_origin(head):
    """The ``Origin`` header of an HTTP request ``head`` (bytes up to the blank line), or None.

    Raises
    ------
    GateError
        ``head`` is not a ``GET`` request line followed by headers.
    """
    lines = head.split(b"\r\n")
    if not lines[0].startswith(b"GET ") or not lines[0].rstrip().endswith((b"HTTP/1.1", b"HTTP/1.0")):
        raise GateError(f"not an HTTP GET request: {lines[0][:80]!r}")
    origin = None
    for line in lines[1:]:
        name, sep, value = line.partition(b":")
        if not sep:
            continue
        if name.strip().lower() == b"origin":
            if origin is not None:
                raise GateError("more than one Origin header")
            origin = value.strip().decode("latin-1")
    return origin


def admitted(origin, allowed):
    """True if a request with ``origin`` (None: no header) may connect; ``allowed``: set of origins."""
    return origin is None or origin.rstrip("/").lower() in allowed


def _refusal(origin):
    body = f"WebSocket from origin {origin[:200]} refused: not the page's own origin\n".encode()
    return (b"HTTP/1.1 403 Forbidden\r\nContent-Type: text/plain\r\nConnection: close\r\n"
            b"Content-Length: " + str(len(body)).encode() + b"\r\n\r\n" + body)


def _read_head(conn):
    """The bytes of the request head (through the blank line) and what followed it."""
    conn.settimeout(HEAD_TIMEOUT_S)
    data = b""
    while b"\r\n\r\n" not in data:
        if len(data) > MAX_HEAD:
            raise GateError(f"request head over {MAX_HEAD} bytes")
        chunk = conn.recv(4096)
        if not chunk:
            raise GateError("connection closed before the request head ended")
        data += chunk
    end = data.index(b"\r\n\r\n") + 4
    conn.settimeout(None)
    return data[:end], data[end:]


def _pump(src, dst):
    """Copy ``src`` to ``dst`` until either side closes, then close both."""
    try:
        while True:
            chunk = src.recv(65536)
            if not chunk:
                break
            dst.sendall(chunk)
    except OSError:
        pass
    finally:
        for s in (src, dst):
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass


class OriginGate:
    """Listen on ``host``:``port``; admit WebSocket upgrades by Origin and relay them to ``upstream``.

    Parameters
    ----------
    host : str
        Public address (127.0.0.1 unless told otherwise).
    port : int
        Public port (0: any free one; see :attr:`port`).
    upstream : (str, int)
        The SDK server's internal address.
    allowed : iterable of str
        Origins a browser page may connect from (``http://127.0.0.1:8766``), compared
        case-insensitively without a trailing slash.
    """

    def __init__(self, host, port, upstream, allowed):
        self.upstream = upstream
        self.allowed = {o.rstrip("/").lower() for o in allowed}
        self.refused = 0  # upgrade requests refused for their Origin
        self._listener = socket.create_server((host, port), backlog=128)
        self.port = self._listener.getsockname()[1]
        self._open = []
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._accept, name="viewer-ws-gate", daemon=True)
        self._thread.start()

    def _accept(self):
        while True:
            try:
                conn, _ = self._listener.accept()
            except OSError:  # closed
                return
            threading.Thread(target=self._serve, args=(conn,), name="viewer-ws-gate-conn", daemon=True).start()

    def _serve(self, conn):
        try:
            head, rest = _read_head(conn)
            origin = request_origin(head)
            if not admitted(origin, self.allowed):
                self.refused += 1
                conn.sendall(_refusal(origin))
                conn.close()
                return
            up = socket.create_connection(self.upstream, timeout=HEAD_TIMEOUT_S)
            up.settimeout(None)
            up.sendall(head + rest)
        except (OSError, GateError):
            conn.close()
            return
        for s in (conn, up):
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        with self._lock:
            self._open += [conn, up]
        threading.Thread(target=_pump, args=(up, conn), name="viewer-ws-gate-down", daemon=True).start()
        _pump(conn, up)
        with self._lock:
            self._open = [s for s in self._open if s not in (conn, up)]
        for s in (conn, up):
            s.close()

    def close(self):
        """Stop listening and cut every relayed connection."""
        try:
            self._listener.shutdown(socket.SHUT_RDWR)  # wakes the blocked accept() (Linux)
        except OSError:
            pass
        self._listener.close()
        with self._lock:
            sockets, self._open = self._open, []
        for s in sockets:
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
