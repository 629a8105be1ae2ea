"""Asyncio links from MAVLink connection strings.

    udpin:HOST:PORT    listen for datagrams (send_to a peer heard; send() goes nowhere)
    udpout:HOST:PORT   send datagrams to HOST:PORT (and read its replies)
    tcp:HOST:PORT      connect to a TCP server
    tcpin:HOST:PORT    accept TCP clients (send() goes to every client, send_to to one)
    DEVICE:BAUD        a serial device or pty, raw mode (e.g. /dev/ttyUSB0:57600)

`udp:` is accepted as `udpin:`, as MAVProxy does. `on_data(data, link_name, peer)` is called
for every datagram or stream read; `Link.datagram` tells which. The peer is hashable: the
(host, port) a datagram came from, a connection id (int) for each TCP connection, the device
path for serial. `on_close(link_name, peer)`, if given, is called when a TCP connection ends.

Links never learn peers themselves (a UDP source that sends junk gets nothing back): the
downlink sends with `send_to` only to peers Ingest has routes for. Writes never block and
never buffer without limit: above WRITE_BUFFER_CAP_BYTES queued on a connection (a TCP client
that does not read) a frame is dropped and counted in `dropped_frames` / `dropped_bytes`.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import logging
import os
import socket
import termios
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Any

from bridges.errors import LinkError
from bridges.udp_batch import BatchReceiver

log = logging.getLogger(__name__)

Peer = Hashable  # (host, port) for UDP, a connection id for TCP, the device path for serial
OnData = Callable[[bytes, str, Peer], None]
OnClose = Callable[[str, Peer], None]
KINDS = ("udpin", "udpout", "tcp", "tcpin")
STREAM_KINDS = ("tcp", "tcpin", "serial")
WRITE_BUFFER_CAP_BYTES = 256 * 1024


UDP_RECV_BUFFER_BYTES = 4 * 1024 * 1024  # capped by net.core.rmem_max


@dataclass(frozen=True)
class LinkSpec:
    kind: str  # udpin | udpout | tcp | tcpin | serial
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0


def parse_url(url: str) -> LinkSpec:
    """Parse a connection string; raises LinkError saying what is wrong."""
    text = url.strip()
    kind, sep, rest = text.partition(":")
    if kind == "udp":
        kind = "udpin"
    if sep and kind in KINDS:
        host, sep2, port_s = rest.rpartition(":")
        if not sep2 or not host:
            raise LinkError(f"connection string {url!r}: expected {kind}:HOST:PORT")
        port = _int(port_s, url, "port")
        if not 0 <= port <= 65535 or (port == 0 and kind in ("udpout", "tcp")):
            raise LinkError(f"connection string {url!r}: port {port} out of range")
        return LinkSpec(kind, host=host, port=port)
    device, sep, baud_s = text.rpartition(":")
    if sep and device.startswith("/"):
        baud = _int(baud_s, url, "baud rate")
        if baud not in _BAUDS:
            raise LinkError(f"connection string {url!r}: unsupported baud rate {baud}")
        return LinkSpec("serial", device=device, baud=baud)
    raise LinkError(
        f"connection string {url!r} not understood; use udpin:HOST:PORT, udpout:HOST:PORT, "
        "tcp:HOST:PORT, tcpin:HOST:PORT or /dev/DEVICE:BAUD"
    )


def is_stream_link(url: str) -> bool:
    """TCP and serial links carry a byte stream (feed_stream); UDP links carry datagrams."""
    try:
        return parse_url(url).kind in STREAM_KINDS
    except LinkError:
        return url.strip().startswith("/dev/")


def _int(text: str, url: str, what: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise LinkError(f"connection string {url!r}: {what} {text!r} is not a number") from None


_BAUDS: dict[int, int] = {
    b: getattr(termios, f"B{b}")
    for b in (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 921600, 1000000)
    if hasattr(termios, f"B{b}")
}


class Link:
    """An open link. Sends never block; what cannot be sent is dropped and counted."""

    def __init__(self, name: str, datagram: bool) -> None:
        self.name = name
        self.datagram = datagram
        self.send_errors = 0
        self.dropped_frames = 0
        self.dropped_bytes = 0

    def send(self, data: bytes) -> None:
        """To the link's one remote (udpout, tcp client, serial; tcpin: every client)."""
        raise NotImplementedError

    def send_to(self, data: bytes, peer: Peer) -> None:
        """To one peer, as `on_data` named it."""
        raise NotImplementedError

    @property
    def local_address(self) -> tuple[str, int]:
        """(host, port) the link's socket is bound to (how a link opened on port 0 learns its
        port); LinkError for a link without one (serial) or one not open."""
        raise LinkError(f"{self.name} has no local address")

    def _drop(self, data: bytes) -> None:
        self.dropped_frames += 1
        self.dropped_bytes += len(data)

    async def close(self) -> None:
        raise NotImplementedError


class _Udp(Link):
    """A UDP socket the link owns: read in batches on the loop (BatchReceiver), written with
    non-blocking sendto (what the kernel's send buffer cannot take is dropped, counted)."""

    def __init__(self, name: str, on_data: OnData, sock: socket.socket, connected: bool) -> None:
        Link.__init__(self, name, datagram=True)
        self._on_data = on_data
        self.sock = sock
        self._connected = connected  # udpout: the socket reaches its one remote only
        self._receiver = BatchReceiver(sock, self._received)
        self._loop = asyncio.get_running_loop()
        self._loop.add_reader(sock.fileno(), self._receiver.drain)
        with contextlib.suppress(OSError):  # the default ~200 KiB: ~0.1 s of a 200-robot swarm
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RECV_BUFFER_BYTES)

    @classmethod
    async def open(cls, name: str, on_data: OnData, spec: LinkSpec) -> _Udp:
        loop = asyncio.get_running_loop()
        infos = await loop.getaddrinfo(spec.host, spec.port, type=socket.SOCK_DGRAM)
        family, kind, proto, _, address = infos[0]
        sock = socket.socket(family, kind, proto)
        try:
            sock.setblocking(False)
            if spec.kind == "udpin":
                sock.bind(address)
            else:
                sock.connect(address)
        except OSError:
            sock.close()
            raise
        return cls(name, on_data, sock, connected=spec.kind == "udpout")

    def _received(self, data: bytes, addr: Any) -> None:
        self._on_data(data, self.name, addr)

    @property
    def receive_errors(self) -> int:
        """Socket errors while reading (ICMP port unreachable on udpout, and the like)."""
        return self._receiver.errors

    def _sendto(self, data: bytes, peer: Any = None) -> None:
        if self.sock.fileno() < 0:
            self.send_errors += 1
            return
        try:
            if peer is None:
                self.sock.send(data)
            else:
                self.sock.sendto(data, peer)
        except BlockingIOError:  # the kernel's send buffer is full: drop, never queue
            self._drop(data)
        except OSError as exc:
            log.debug("%s: %s", self.name, exc)
            self.send_errors += 1

    def send(self, data: bytes) -> None:
        if not self._connected:  # udpin: no one remote; never every source heard
            self._drop(data)
            return
        self._sendto(data)

    def send_to(self, data: bytes, peer: Peer) -> None:
        if self._connected:  # a connected socket reaches its remote only
            self.send(data)
            return
        if not (isinstance(peer, tuple) and len(peer) >= 2):
            self.send_errors += 1
            return
        self._sendto(data, peer)

    async def close(self) -> None:
        if self.sock.fileno() >= 0:
            self._loop.remove_reader(self.sock.fileno())
            self.sock.close()

    @property
    def local_address(self) -> tuple[str, int]:
        if self.sock.fileno() < 0:
            raise LinkError(f"{self.name} is not open")
        addr: tuple[str, int] = self.sock.getsockname()[:2]
        return addr


_CONNECTION_IDS = itertools.count(1)


class _Stream(Link):
    """A TCP client, or a TCP server with any number of clients (each its own peer id)."""

    def __init__(self, name: str, on_data: OnData, on_close: OnClose | None = None) -> None:
        super().__init__(name, datagram=False)
        self._on_data = on_data
        self._on_close = on_close
        self._writers: dict[int, asyncio.StreamWriter] = {}
        self._tasks: set[asyncio.Task[None]] = set()
        self.server: asyncio.Server | None = None

    @property
    def peers(self) -> tuple[int, ...]:
        """Connection ids of the open connections."""
        return tuple(self._writers)

    def attach(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        conn = next(_CONNECTION_IDS)
        self._writers[conn] = writer
        task = asyncio.get_running_loop().create_task(self._read(conn, reader, writer))
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    async def _read(
        self, conn: int, reader: asyncio.StreamReader, writer: asyncio.StreamWriter
    ) -> None:
        try:
            while data := await reader.read(65536):
                self._on_data(data, self.name, conn)
        except (ConnectionError, OSError) as exc:
            log.info("%s: connection lost (%s)", self.name, exc)
        finally:
            self._writers.pop(conn, None)
            writer.close()
            if self._on_close is not None:
                self._on_close(self.name, conn)

    def _write(self, w: asyncio.StreamWriter, data: bytes) -> None:
        if w.is_closing():
            self.send_errors += 1
        elif w.transport.get_write_buffer_size() + len(data) > WRITE_BUFFER_CAP_BYTES:
            self._drop(data)  # a client that does not read: never buffer without limit
        else:
            w.write(data)

    def send(self, data: bytes) -> None:
        for w in list(self._writers.values()):
            self._write(w, data)

    def send_to(self, data: bytes, peer: Peer) -> None:
        w = self._writers.get(peer) if isinstance(peer, int) else None
        if w is None:
            self.send_errors += 1  # that connection has gone
            return
        self._write(w, data)

    async def close(self) -> None:
        if self.server is not None:
            self.server.close()
        for w in list(self._writers.values()):
            w.close()
        for t in list(self._tasks):
            t.cancel()
        for t in list(self._tasks):
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await t
        if self.server is not None:
            await self.server.wait_closed()

    @property
    def local_address(self) -> tuple[str, int]:
        if self.server is None or not self.server.sockets:
            raise LinkError(f"{self.name} is not listening")
        addr: tuple[str, int] = self.server.sockets[0].getsockname()[:2]
        return addr


class _Serial(Link):
    """A serial device or pty in raw mode, read through the event loop."""

    def __init__(self, name: str, on_data: OnData, fd: int, device: str) -> None:
        super().__init__(name, datagram=False)
        self._on_data = on_data
        self._fd = fd
        self.device = device
        self._loop = asyncio.get_running_loop()
        self._loop.add_reader(fd, self._readable)
        self._closed = False

    def _readable(self) -> None:
        try:
            data = os.read(self._fd, 65536)
        except BlockingIOError:
            return
        except OSError as exc:  # the other end went away (EIO on a pty)
            log.info("%s: read failed (%s)", self.name, exc)
            self._loop.remove_reader(self._fd)
            return
        if data:
            self._on_data(data, self.name, self.device)

    def send(self, data: bytes) -> None:
        if self._closed:
            self.send_errors += 1
            return
        view = memoryview(data)
        while view:
            try:
                n = os.write(self._fd, view)
            except BlockingIOError:
                self._drop(bytes(view))  # the device is full: drop, as a radio would
                return
            except OSError as exc:
                log.info("%s: write failed (%s)", self.name, exc)
                self.send_errors += 1
                return
            view = view[n:]

    def send_to(self, data: bytes, peer: Peer) -> None:
        if peer != self.device:
            self.send_errors += 1
            return
        self.send(data)

    async def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._loop.remove_reader(self._fd)
            os.close(self._fd)


def _open_serial(spec: LinkSpec, name: str, on_data: OnData) -> _Serial:
    try:
        fd = os.open(spec.device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    except OSError as exc:
        raise LinkError(f"cannot open serial device {spec.device}: {exc.strerror}") from None
    try:
        attrs = termios.tcgetattr(fd)
        iflag, oflag, cflag, lflag = attrs[0], attrs[1], attrs[2], attrs[3]
        iflag &= ~(
            termios.IGNBRK
            | termios.BRKINT
            | termios.PARMRK
            | termios.ISTRIP
            | termios.INLCR
            | termios.IGNCR
            | termios.ICRNL
            | termios.IXON
            | termios.IXOFF
        )
        oflag &= ~termios.OPOST
        lflag &= ~(termios.ECHO | termios.ECHONL | termios.ICANON | termios.ISIG | termios.IEXTEN)
        cflag &= ~(termios.CSIZE | termios.PARENB | termios.CRTSCTS)
        cflag |= termios.CS8 | termios.CLOCAL | termios.CREAD
        speed = _BAUDS[spec.baud]
        cc = attrs[6]
        cc[termios.VMIN] = 0
        cc[termios.VTIME] = 0
        termios.tcsetattr(fd, termios.TCSANOW, [iflag, oflag, cflag, lflag, speed, speed, cc])
    except termios.error as exc:
        os.close(fd)
        raise LinkError(f"{spec.device} is not a serial device or pty ({exc})") from None
    return _Serial(name, on_data, fd, spec.device)


async def open_link(url: str, on_data: OnData, on_close: OnClose | None = None) -> Link:
    """Open the link a connection string names; raises LinkError if it cannot.

    on_close(link_name, peer): a TCP connection ended (drop what was kept for that peer)."""
    spec = parse_url(url)
    name = url.strip()
    try:
        if spec.kind in ("udpin", "udpout"):
            return await _Udp.open(name, on_data, spec)
        if spec.kind == "tcp":
            reader, writer = await asyncio.open_connection(spec.host, spec.port)
            link = _Stream(name, on_data, on_close)
            link.attach(reader, writer)
            return link
        if spec.kind == "tcpin":
            link = _Stream(name, on_data, on_close)
            link.server = await asyncio.start_server(link.attach, spec.host, spec.port)
            return link
    except OSError as exc:
        raise LinkError(f"cannot open {name}: {exc.strerror or exc}") from None
    return _open_serial(spec, name, on_data)
