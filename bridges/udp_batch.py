"""Read every datagram a UDP socket holds, many per system call, without giving up the GIL.

Why: the engine thread decodes with the GIL held. Each time the event loop's thread releases
the GIL for a system call (one `recvfrom` per datagram, as asyncio's datagram transport does),
it may wait a whole switch interval to get it back while the engine is busy. Under a flood of
valid frames that halves the loop's reading rate, the kernel's receive buffer overflows, and
the kernel drops datagrams of every source alike: the per-source fairness of the inbox comes
too late. `recvmmsg(2)` with MSG_DONTWAIT, called through `ctypes.PyDLL` (which keeps the
GIL; the call never blocks), takes up to BATCH datagrams per call, so the loop keeps the GIL
for the whole drain.

Linux has recvmmsg; elsewhere `drain` falls back to a loop of non-blocking `recvfrom`.
"""

from __future__ import annotations

import ctypes
import errno
import socket
import struct
import sys
from collections.abc import Callable
from typing import Any

BATCH = 64  # datagrams per recvmmsg call
SLOT_BYTES = 65536  # the largest UDP payload fits: nothing is cut short
MSG_DONTWAIT = 0x40
_SOCKADDR_BYTES = 28  # sockaddr_in6, the larger of the two

Address = tuple[Any, ...]  # (host, port) for IPv4, (host, port, flowinfo, scope_id) for IPv6
OnDatagram = Callable[[bytes, Address], None]


class _IoVec(ctypes.Structure):
    _fields_ = [("iov_base", ctypes.c_void_p), ("iov_len", ctypes.c_size_t)]


class _MsgHdr(ctypes.Structure):
    _fields_ = [
        ("msg_name", ctypes.c_void_p),
        ("msg_namelen", ctypes.c_uint32),
        ("msg_iov", ctypes.POINTER(_IoVec)),
        ("msg_iovlen", ctypes.c_size_t),
        ("msg_control", ctypes.c_void_p),
        ("msg_controllen", ctypes.c_size_t),
        ("msg_flags", ctypes.c_int),
    ]


class _MMsgHdr(ctypes.Structure):
    _fields_ = [("msg_hdr", _MsgHdr), ("msg_len", ctypes.c_uint)]


def _recvmmsg() -> Any:
    if not sys.platform.startswith("linux"):
        return None
    try:
        fn = ctypes.PyDLL(None, use_errno=True).recvmmsg  # PyDLL: the GIL stays held
    except (AttributeError, OSError):
        return None
    fn.argtypes = [
        ctypes.c_int,
        ctypes.POINTER(_MMsgHdr),
        ctypes.c_uint,
        ctypes.c_int,
        ctypes.c_void_p,
    ]
    fn.restype = ctypes.c_int
    return fn


_RECVMMSG = _recvmmsg()


def _address(raw: bytes) -> Address:
    family = struct.unpack_from("=H", raw)[0]
    port = struct.unpack_from("!H", raw, 2)[0]
    if family == socket.AF_INET6:
        flowinfo, scope_id = (
            struct.unpack_from("!I", raw, 4)[0],
            struct.unpack_from("=I", raw, 24)[0],
        )
        return (socket.inet_ntop(socket.AF_INET6, raw[8:24]), port, flowinfo, scope_id)
    return (socket.inet_ntop(socket.AF_INET, raw[4:8]), port)


class BatchReceiver:
    """Drains one non-blocking UDP socket into `on_datagram(data, address)`.

    `drain()` reads until the socket is empty or `max_datagrams` were read, and returns how
    many it read. Socket errors (ICMP port unreachable on a connected socket) are counted in
    `errors`, never raised. `batched` says whether recvmmsg is in use."""

    def __init__(self, sock: socket.socket, on_datagram: OnDatagram) -> None:
        self.sock = sock
        self.on_datagram = on_datagram
        self.errors = 0
        self.batched = _RECVMMSG is not None
        if self.batched:
            self._data = ctypes.create_string_buffer(BATCH * SLOT_BYTES)
            self._names = ctypes.create_string_buffer(BATCH * _SOCKADDR_BYTES)
            self._iov = (_IoVec * BATCH)()
            self._msgs = (_MMsgHdr * BATCH)()
            base = self._data_at = ctypes.addressof(self._data)
            names = self._names_at = ctypes.addressof(self._names)
            for k in range(BATCH):
                self._iov[k].iov_base, self._iov[k].iov_len = base + k * SLOT_BYTES, SLOT_BYTES
                hdr = self._msgs[k].msg_hdr
                hdr.msg_name = names + k * _SOCKADDR_BYTES
                hdr.msg_iov = ctypes.pointer(self._iov[k])
                hdr.msg_iovlen = 1

    def drain(self, max_datagrams: int = 16 * BATCH) -> int:
        read = 0
        while read < max_datagrams:
            n = self._batch() if self.batched else self._one()
            if n <= 0:
                break
            read += n
        return read

    def _batch(self) -> int:
        msgs = self._msgs
        for k in range(BATCH):
            msgs[k].msg_hdr.msg_namelen = _SOCKADDR_BYTES
        n = int(_RECVMMSG(self.sock.fileno(), msgs, BATCH, MSG_DONTWAIT, None))
        if n < 0:
            err = ctypes.get_errno()
            if err not in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EINTR):
                self.errors += 1
                return 1 if err == errno.ECONNREFUSED else 0  # refused: more may be waiting
            return 0
        data, names, at = self._data_at, self._names_at, ctypes.string_at
        for k in range(n):
            datagram = at(data + k * SLOT_BYTES, msgs[k].msg_len)  # a copy of this one only
            self.on_datagram(datagram, _address(at(names + k * _SOCKADDR_BYTES, _SOCKADDR_BYTES)))
        return n

    def _one(self) -> int:
        try:
            data, addr = self.sock.recvfrom(SLOT_BYTES)
        except (BlockingIOError, InterruptedError):
            return 0
        except OSError:
            self.errors += 1
            return 1
        self.on_datagram(data, addr)
        return 1
