"""Asyncio links from MAVLink connection strings.

    udpin:HOST:PORT    listen for datagrams (replies go to every peer heard)
    udpout:HOST:PORT   send datagrams to HOST:PORT (and read its replies)
    tcp:HOST:PORT      connect to a TCP server
    tcpin:HOST:PORT    accept TCP clients (sends go to every client)
    DEVICE:BAUD        a serial device or pty, raw mode (e.g. /dev/ttyUSB0:57600)

`udp:` is accepted as `udpin:`, as MAVProxy does. `on_data(data, link_name)` is called for
every datagram or stream read; `Link.datagram` tells which.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import socket
import termios
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from bridges.errors import LinkError

log = logging.getLogger(__name__)

OnData = Callable[[bytes, str], None]
KINDS = ("udpin", "udpout", "tcp", "tcpin")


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
    """An open link. send() never blocks; bytes that cannot be sent are counted and dropped."""

    def __init__(self, name: str, datagram: bool) -> None:
        self.name = name
        self.datagram = datagram
        self.send_errors = 0

    def send(self, data: bytes) -> None:
        raise NotImplementedError

    async def close(self) -> None:
        raise NotImplementedError


class _Udp(Link, asyncio.DatagramProtocol):
    def __init__(self, name: str, on_data: OnData, remote: tuple[str, int] | None) -> None:
        Link.__init__(self, name, datagram=True)
        self._on_data = on_data
        self._remote = remote
        self._peers: dict[Any, None] = {}
        self.transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]
        sock = transport.get_extra_info("socket")
        if sock is not None:  # the default ~200 KiB holds only ~0.1 s of a 200-robot swarm
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RECV_BUFFER_BYTES)

    def datagram_received(self, data: bytes, addr: Any) -> None:
        if self._remote is None and addr not in self._peers:
            self._peers[addr] = None
        self._on_data(data, self.name)

    def error_received(self, exc: Exception) -> None:
        log.debug("%s: %s", self.name, exc)
        self.send_errors += 1

    def send(self, data: bytes) -> None:
        if self.transport is None or self.transport.is_closing():
            self.send_errors += 1
            return
        if self._remote is not None:
            self.transport.sendto(data)  # a connected socket: its one remote
        else:
            for peer in self._peers:
                self.transport.sendto(data, peer)

    async def close(self) -> None:
        if self.transport is not None:
            self.transport.close()

    @property
    def local_address(self) -> tuple[str, int]:
        if self.transport is None:
            raise LinkError(f"{self.name} is not open")
        addr: tuple[str, int] = self.transport.get_extra_info("sockname")[:2]
        return addr


class _Stream(Link):
    """A TCP client, or a TCP server with any number of clients."""

    def __init__(self, name: str, on_data: OnData) -> None:
        super().__init__(name, datagram=False)
        self._on_data = on_data
        self._writers: list[asyncio.StreamWriter] = []
        self._tasks: set[asyncio.Task[None]] = set()
        self.server: asyncio.Server | None = None

    def attach(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self._writers.append(writer)
        task = asyncio.get_running_loop().create_task(self._read(reader, writer))
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    async def _read(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            while data := await reader.read(65536):
                self._on_data(data, self.name)
        except (ConnectionError, OSError) as exc:
            log.info("%s: connection lost (%s)", self.name, exc)
        finally:
            if writer in self._writers:
                self._writers.remove(writer)
            writer.close()

    def send(self, data: bytes) -> None:
        for w in list(self._writers):
            if w.is_closing():
                self.send_errors += 1
                continue
            w.write(data)

    async def close(self) -> None:
        if self.server is not None:
            self.server.close()
        for w in list(self._writers):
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

    def __init__(self, name: str, on_data: OnData, fd: int) -> None:
        super().__init__(name, datagram=False)
        self._on_data = on_data
        self._fd = fd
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
            self._on_data(data, self.name)

    def send(self, data: bytes) -> None:
        if self._closed:
            self.send_errors += 1
            return
        view = memoryview(data)
        while view:
            try:
                n = os.write(self._fd, view)
            except BlockingIOError:
                self.send_errors += 1  # the device is full: drop, as a radio would
                return
            except OSError as exc:
                log.info("%s: write failed (%s)", self.name, exc)
                self.send_errors += 1
                return
            view = view[n:]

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
    return _Serial(name, on_data, fd)


async def open_link(url: str, on_data: OnData) -> Link:
    """Open the link a connection string names; raises LinkError if it cannot."""
    spec = parse_url(url)
    name = url.strip()
    loop = asyncio.get_running_loop()
    try:
        if spec.kind in ("udpin", "udpout"):
            remote = (spec.host, spec.port) if spec.kind == "udpout" else None
            proto = _Udp(name, on_data, remote)
            local = (spec.host, spec.port) if spec.kind == "udpin" else None
            kwargs: dict[str, Any] = {"local_addr": local} if local else {"remote_addr": remote}
            await loop.create_datagram_endpoint(lambda: proto, **kwargs)
            return proto
        if spec.kind == "tcp":
            reader, writer = await asyncio.open_connection(spec.host, spec.port)
            link = _Stream(name, on_data)
            link.attach(reader, writer)
            return link
        if spec.kind == "tcpin":
            link = _Stream(name, on_data)
            link.server = await asyncio.start_server(link.attach, spec.host, spec.port)
            return link
    except OSError as exc:
        raise LinkError(f"cannot open {name}: {exc.strerror or exc}") from None
    return _open_serial(spec, name, on_data)
