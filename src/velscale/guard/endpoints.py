"""The guard's two ends, in pymavlink's ``mavlink_connection`` syntax: UDP and TCP.

- ``udpin:HOST:PORT`` (or ``udp:``) binds HOST:PORT and answers the last sender; ``udpout:HOST:PORT``
  sends to HOST:PORT. Each `recv` is one datagram (`Endpoint`).
- ``tcpin:HOST:PORT`` listens on HOST:PORT and serves one connection at a time (a new one is
  accepted when the current one closes); ``tcp:HOST:PORT`` connects to HOST:PORT at start (an
  error naming the endpoint when nothing listens there) and, if the peer closes, connects again
  at most once a second. A TCP end is a byte stream (``stream`` is True): the guard forwards what it
  receives there message by message as pymavlink frames them (`TcpEndpoint`).

Serial ports and the other kinds of ``mavlink_connection`` (``udpbcast:``, files) are not
supported: the guard is a network proxy, tested on 127.0.0.1.
"""

from __future__ import annotations

import errno
import socket
import time

from velscale.errors import ValidationError

__all__ = ["KINDS", "Endpoint", "TcpEndpoint", "open_endpoint"]

#: The endpoint kinds the guard opens.
KINDS = ("udpin", "udp", "udpout", "tcpin", "tcp")
_MAX_DATAGRAM = 65535
#: Seconds between two attempts of a ``tcp:`` end to connect again, and the limit of one attempt.
RECONNECT_S = 1.0
CONNECT_TIMEOUT_S = 2.0


def _parse(text: str) -> tuple[str, str, int]:
    kind, _, rest = text.partition(":")
    host, _, port_text = rest.rpartition(":")
    kind = kind.lower()
    if kind not in KINDS or not host or not port_text.isdigit():
        raise ValidationError(
            f"endpoint {text!r} must be udpin:HOST:PORT, udpout:HOST:PORT, tcpin:HOST:PORT or "
            "tcp:HOST:PORT (pymavlink syntax)"
        )
    port = int(port_text)
    if port > 65535:
        raise ValidationError(f"endpoint {text!r}: port {port} must be <= 65535")
    return kind, host, port


def _address(text: str, host: str, port: int) -> tuple[str, int]:
    try:
        return socket.gethostbyname(host), port
    except OSError as exc:
        raise ValidationError(f"endpoint {text!r}: unknown host {host!r} ({exc})") from None


def open_endpoint(text: str) -> Endpoint | TcpEndpoint:
    """The end for `text` (module docstring); a `ValidationError` naming it when the syntax, the
    port or the host is bad, or a ``tcp:`` end finds nothing listening."""
    kind, _, _ = _parse(text)
    return TcpEndpoint(text) if kind in ("tcpin", "tcp") else Endpoint(text)


class Endpoint:
    """One UDP end: ``udpin`` binds and answers the last sender; ``udpout`` sends to a fixed address.
    Datagrams: `recv` returns one whole datagram (``stream`` is False).

    Parameters
    ----------
    text : str
        ``udpin:HOST:PORT`` (or ``udp:``, as in pymavlink's ``mavlink_connection``) or
        ``udpout:HOST:PORT``.
    """

    stream = False

    def __init__(self, text: str):
        kind, host, port = _parse(text)
        if kind not in ("udpin", "udp", "udpout"):
            raise ValidationError(f"endpoint {text!r}: {kind!r} is not a UDP endpoint")
        self.text = text
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
        self.server = kind in ("udpin", "udp")
        try:
            addr = _address(text, host, port)
        except ValidationError:
            self.sock.close()
            raise
        if self.server:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                self.sock.bind(addr)
            except OSError as exc:
                self.sock.close()
                raise ValidationError(
                    f"endpoint {text!r}: cannot listen ({exc.strerror})"
                ) from None
            self.peer: tuple[str, int] | None = None
        else:
            self.peer = addr
        self.sock.setblocking(False)

    @property
    def address(self) -> tuple[str, int]:
        """The local (host, port) of the socket."""
        host, port = self.sock.getsockname()
        return str(host), int(port)

    def fileno(self) -> int:
        """For select."""
        return self.sock.fileno()

    def recv(self) -> bytes | None:
        """One datagram, or None when none is waiting."""
        try:
            data, addr = self.sock.recvfrom(_MAX_DATAGRAM)
        except (BlockingIOError, InterruptedError):
            return None
        except OSError as exc:  # ICMP port unreachable from a peer not yet up
            if exc.errno in (errno.ECONNREFUSED, errno.EAGAIN):
                return None
            raise
        if self.server:
            self.peer = addr
        return data

    def send(self, data: bytes) -> bool:
        """Send to the peer; False when there is none yet (udpin before the first datagram)."""
        if self.peer is None:
            return False
        try:
            self.sock.sendto(data, self.peer)
        except OSError as exc:
            if exc.errno in (errno.ECONNREFUSED, errno.EAGAIN, errno.ENOBUFS):
                return False
            raise
        return True

    def close(self) -> None:
        """Close the socket."""
        self.sock.close()


class TcpEndpoint:
    """One TCP end: ``tcpin`` listens and serves one connection at a time, ``tcp`` connects (see
    the module docstring). The same methods as `Endpoint`; `recv` returns the bytes that arrived
    (any framing: ``stream`` is True)."""

    stream = True

    def __init__(self, text: str):
        kind, host, port = _parse(text)
        if kind not in ("tcpin", "tcp"):
            raise ValidationError(f"endpoint {text!r}: {kind!r} is not a TCP endpoint")
        self.text = text
        self.server = kind == "tcpin"
        self._addr = _address(text, host, port)
        self._conn: socket.socket | None = None
        self._listener: socket.socket | None = None
        self._next_attempt = 0.0
        if self.server:
            lsock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            lsock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                lsock.bind(self._addr)
                lsock.listen(1)
            except OSError as exc:
                lsock.close()
                raise ValidationError(
                    f"endpoint {text!r}: cannot listen ({exc.strerror})"
                ) from None
            lsock.setblocking(False)
            self._listener = lsock
        elif not self._connect():
            raise ValidationError(
                f"endpoint {text!r}: cannot connect to {host}:{port} (nothing listens there?)"
            )

    def _connect(self) -> bool:
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.settimeout(CONNECT_TIMEOUT_S)
        try:
            sock.connect(self._addr)
        except OSError:
            sock.close()
            self._next_attempt = time.monotonic() + RECONNECT_S
            return False
        self._use(sock)
        return True

    def _use(self, sock: socket.socket) -> None:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)  # a setpoint is one small write
        sock.setblocking(False)
        self._conn = sock

    def _drop(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None
            self._next_attempt = time.monotonic() + RECONNECT_S

    @property
    def connected(self) -> bool:
        """True while a connection is open."""
        return self._conn is not None

    @property
    def address(self) -> tuple[str, int]:
        """The local (host, port): of the listening socket (``tcpin``) or of the connection."""
        sock = self._listener or self._conn
        if sock is None:
            return self._addr
        host, port = sock.getsockname()
        return str(host), int(port)

    def fileno(self) -> int:
        """For select: the connection, else the listening socket (``tcpin``), else -1."""
        sock = self._conn or self._listener
        return sock.fileno() if sock is not None else -1

    def recv(self) -> bytes | None:
        """The bytes waiting (None when none): a ``tcpin`` end without a connection accepts one;
        a closed connection is dropped (``tcp``: connected again later, `maintain`)."""
        if self._conn is None:
            if self._listener is not None:
                try:
                    sock, _ = self._listener.accept()
                except (BlockingIOError, InterruptedError):
                    return None
                self._use(sock)
            return None
        try:
            data = self._conn.recv(_MAX_DATAGRAM)
        except (BlockingIOError, InterruptedError):
            return None
        except OSError:
            data = b""
        if not data:
            self._drop()
            return None
        return data

    def maintain(self) -> None:
        """A ``tcp`` end without a connection tries to connect again (at most once a second)."""
        if self._conn is None and not self.server and time.monotonic() >= self._next_attempt:
            self._connect()

    def send(self, data: bytes) -> bool:
        """Send all of `data`; False when there is no connection (or it just closed)."""
        if self._conn is None:
            return False
        try:
            self._conn.setblocking(True)  # small writes: the kernel buffer takes them at once
            self._conn.settimeout(CONNECT_TIMEOUT_S)
            self._conn.sendall(data)
        except OSError as exc:
            if exc.errno not in (errno.EPIPE, errno.ECONNRESET, None):
                raise
            self._drop()
            return False
        finally:
            if self._conn is not None:
                self._conn.setblocking(False)
        return True

    def close(self) -> None:
        """Close the connection and the listening socket."""
        self._drop()
        if self._listener is not None:
            self._listener.close()
            self._listener = None
