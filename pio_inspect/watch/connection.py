"""Connection strings and the links they open: UDP in / out, TCP client, serial port.

:func:`parse_connection` reads ``udpin:HOST:PORT``, ``udpout:HOST:PORT``, ``tcp:HOST:PORT`` or
``serial:DEVICE:BAUD`` into a :class:`Connection` and nothing else: a connection string is never
treated as a file name or a program (pymavlink's ``mavlink_connection`` runs some names as commands
and opens others as files; it is not used). :func:`open_link` opens exactly the socket or device
named and returns a :class:`Link` that reads bytes with a timeout.

Failures (a port in use, a host that does not resolve, a refused TCP connection, a serial device
that does not exist, pyserial missing) raise :class:`~.errors.WatchError` with one sentence naming
the connection and what to do.
"""

from __future__ import annotations

import contextlib
import errno
import select
import socket
from dataclasses import dataclass
from typing import Any, Literal, Protocol

from .errors import WatchError

__all__ = ["KINDS", "Connection", "Link", "open_link", "parse_connection"]

Kind = Literal["udpin", "udpout", "tcp", "serial"]
#: The connection kinds, as written before the first colon.
KINDS: tuple[Kind, ...] = ("udpin", "udpout", "tcp", "serial")
_READ_BYTES = 65536
_TCP_CONNECT_TIMEOUT_S = 5.0
_UDP_RECEIVE_BUFFER = 4 << 20


@dataclass(frozen=True)
class Connection:
    """A parsed connection string.

    Attributes
    ----------
    kind
        ``"udpin"`` (listen on HOST:PORT), ``"udpout"`` (send to HOST:PORT and read the replies),
        ``"tcp"`` (connect to HOST:PORT) or ``"serial"`` (DEVICE at BAUD).
    host, port
        Address of a socket kind ("" / 0 for serial).
    device, baud
        Serial device and its rate [bit/s] ("" / 0 for sockets).
    """

    kind: Kind
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    def __str__(self) -> str:
        if self.kind == "serial":
            return f"serial:{self.device}:{self.baud}"
        return f"{self.kind}:{self.host}:{self.port}"


def _number(text: str, what: str, spec: str, low: int, high: int) -> int:
    if not text.isdigit() or not low <= int(text) <= high:
        raise WatchError(
            f"{spec}: the {what} must be a whole number from {low} to {high}, got {text!r}."
        )
    return int(text)


def parse_connection(spec: str) -> Connection:
    """Parse ``KIND:HOST:PORT`` or ``serial:DEVICE:BAUD``.

    Raises
    ------
    WatchError
        The string is not one of the four forms (the message lists them).
    """
    forms = "udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or serial:DEVICE:BAUD"
    word, sep, rest = spec.partition(":")
    kind = next((k for k in KINDS if k == word), None)
    if not sep or kind is None:
        raise WatchError(f"{spec!r} is not a connection; give {forms} (e.g. udpin:0.0.0.0:14550).")
    left, sep, right = rest.rpartition(":")
    if not sep or not left:
        raise WatchError(
            f"{spec!r}: missing {'DEVICE:BAUD' if kind == 'serial' else 'HOST:PORT'}; give {forms}."
        )
    if kind == "serial":
        return Connection("serial", device=left, baud=_number(right, "baud rate", spec, 50, 20_000_000))
    host = left[1:-1] if left.startswith("[") and left.endswith("]") else left
    return Connection(kind, host=host, port=_number(right, "port", spec, 1, 65535))


class Link(Protocol):
    """An open connection: bytes in with a timeout, bytes out, closed once."""

    connection: Connection
    #: True when reads return whole datagrams (a frame never spans two reads).
    datagram: bool

    def read(self, timeout_s: float) -> bytes:
        """Bytes received within ``timeout_s`` (b"" when none arrived). [s]"""

    def write(self, data: bytes) -> None:
        """Send ``data`` (dropped where the link has nowhere to send it yet)."""

    def close(self) -> None: ...


class _SocketLink:
    def __init__(self, connection: Connection, sock: socket.socket, datagram: bool) -> None:
        self.connection = connection
        self.datagram = datagram
        self._sock = sock
        #: True once a TCP peer has closed the connection.
        self.finished = False
        self._peer: Any = None
        if connection.kind == "udpout":
            self._peer = (connection.host, connection.port)

    def read(self, timeout_s: float) -> bytes:
        ready, _, _ = select.select([self._sock], [], [], max(timeout_s, 0.0))
        if not ready:
            return b""
        try:
            if self.datagram:
                data, addr = self._sock.recvfrom(_READ_BYTES)
                if self.connection.kind == "udpin":
                    self._peer = addr
                return data
            data = self._sock.recv(_READ_BYTES)
        except (ConnectionRefusedError, ConnectionResetError):
            return b""
        if not data:  # the TCP peer closed the connection: the link has ended
            self.finished = True
        return data

    def write(self, data: bytes) -> None:
        try:
            if self.datagram:
                if self._peer is not None:
                    self._sock.sendto(data, self._peer)
            else:
                self._sock.sendall(data)
        except OSError:
            pass  # a notification that cannot be sent is not worth stopping the watch for

    def close(self) -> None:
        self._sock.close()


class _SerialLink:
    datagram = False

    def __init__(self, connection: Connection, port: Any) -> None:
        self.connection = connection
        self._port = port

    def read(self, timeout_s: float) -> bytes:
        self._port.timeout = max(timeout_s, 0.0)
        first = self._port.read(1)
        if not first:
            return b""
        waiting = int(self._port.in_waiting)
        return bytes(first) + (bytes(self._port.read(waiting)) if waiting else b"")

    def write(self, data: bytes) -> None:
        self._port.write(data)

    def close(self) -> None:
        self._port.close()


def _udp(connection: Connection) -> _SocketLink:
    try:
        infos = socket.getaddrinfo(connection.host, connection.port, type=socket.SOCK_DGRAM)
    except socket.gaierror as exc:
        raise WatchError(
            f"{connection}: the host {connection.host!r} cannot be resolved ({exc.strerror})."
        ) from exc
    family, _, _, _, addr = infos[0]
    sock = socket.socket(family, socket.SOCK_DGRAM)
    with contextlib.suppress(OSError):  # room for a few seconds of a busy link during an analysis
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _UDP_RECEIVE_BUFFER)
    if connection.kind == "udpin":
        try:
            sock.bind(addr)
        except OSError as exc:
            sock.close()
            if exc.errno == errno.EADDRINUSE:
                raise WatchError(
                    f"{connection}: port {connection.port} is already in use (another ground station "
                    "or watcher listens on it); close it or choose another port."
                ) from exc
            raise WatchError(f"{connection}: cannot listen there ({exc.strerror or exc}).") from exc
    else:
        sock.bind(("0.0.0.0", 0) if family == socket.AF_INET else ("::", 0))
    return _SocketLink(connection, sock, datagram=True)


def _tcp(connection: Connection) -> _SocketLink:
    try:
        sock = socket.create_connection(
            (connection.host, connection.port), timeout=_TCP_CONNECT_TIMEOUT_S
        )
    except socket.gaierror as exc:
        raise WatchError(
            f"{connection}: the host {connection.host!r} cannot be resolved ({exc.strerror})."
        ) from exc
    except OSError as exc:
        raise WatchError(
            f"{connection}: cannot connect ({exc.strerror or exc}); is the simulator, MAVProxy or "
            "mavlink-router serving TCP there?"
        ) from exc
    sock.settimeout(None)
    return _SocketLink(connection, sock, datagram=False)


def _serial(connection: Connection) -> _SerialLink:
    try:
        import serial  # type: ignore[import-untyped]
    except ImportError as exc:
        raise WatchError(
            f"{connection}: serial ports need pyserial; install it with pip install 'pio-inspect[serial]'."
        ) from exc
    try:
        port = serial.Serial(connection.device, connection.baud, timeout=0.1)
    except (serial.SerialException, OSError, ValueError) as exc:
        raise WatchError(
            f"{connection}: cannot open the serial device {connection.device!r} ({exc}); check the "
            "name (ls /dev/tty*) and that nothing else holds it."
        ) from exc
    return _SerialLink(connection, port)


def open_link(connection: Connection) -> Link:
    """Open the socket or device ``connection`` names (and nothing else)."""
    if connection.kind in ("udpin", "udpout"):
        return _udp(connection)
    if connection.kind == "tcp":
        return _tcp(connection)
    return _serial(connection)
