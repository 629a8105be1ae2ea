"""The batch receiver on real loopback sockets: every datagram, whole, in order, with the
address it came from; both the recvmmsg path and the portable fallback."""

import socket
import time

import numpy as np
import pytest

from bridges import udp_batch
from bridges.udp_batch import BATCH, BatchReceiver


def _bound(family: int, host: str) -> socket.socket:
    sock = socket.socket(family, socket.SOCK_DGRAM)
    sock.bind((host, 0))
    sock.setblocking(False)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * 1024 * 1024)
    return sock


def _sizes(n: int) -> list[int]:
    rng = np.random.default_rng(4)
    return [0, 1, 65507] + [int(s) for s in rng.integers(1, 2000, n - 3)]


@pytest.mark.parametrize("batched", [True, False], ids=["recvmmsg", "recvfrom"])
def test_every_datagram_whole_in_order_with_its_sender(
    batched: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    if batched and udp_batch._RECVMMSG is None:
        pytest.skip("no recvmmsg on this platform")
    if not batched:
        monkeypatch.setattr(udp_batch, "_RECVMMSG", None)
    rx = _bound(socket.AF_INET, "127.0.0.1")
    senders = [_bound(socket.AF_INET, "127.0.0.1") for _ in range(2)]
    sizes = _sizes(3 * BATCH + 5)  # more than one batch, and a part one
    sent = []
    for k, size in enumerate(sizes):
        tx = senders[k % 2]
        payload = bytes([k % 256]) * size
        tx.sendto(payload, rx.getsockname())
        sent.append((payload, tx.getsockname()))
    got: list[tuple[bytes, tuple]] = []
    receiver = BatchReceiver(rx, lambda data, addr: got.append((data, addr)))
    assert receiver.batched is batched
    assert receiver.drain() == len(sizes)
    assert got == sent
    assert receiver.drain() == 0  # empty: returns at once, nothing invented
    for s in (rx, *senders):
        s.close()


def test_ipv6_addresses_are_asyncios_four_tuples() -> None:
    if not socket.has_ipv6:
        pytest.skip("no IPv6")
    try:
        rx, tx = _bound(socket.AF_INET6, "::1"), _bound(socket.AF_INET6, "::1")
    except OSError:
        pytest.skip("no IPv6 loopback here")
    tx.sendto(b"six", rx.getsockname())
    got: list[tuple[bytes, tuple]] = []
    BatchReceiver(rx, lambda data, addr: got.append((data, addr))).drain()
    assert got == [(b"six", tx.getsockname())]  # (host, port, flowinfo, scope_id)


def test_drain_stops_at_its_bound_and_keeps_the_rest() -> None:
    rx, tx = _bound(socket.AF_INET, "127.0.0.1"), _bound(socket.AF_INET, "127.0.0.1")
    for k in range(3 * BATCH):
        tx.sendto(k.to_bytes(2, "big"), rx.getsockname())
    got: list[bytes] = []
    receiver = BatchReceiver(rx, lambda data, addr: got.append(data))
    assert receiver.drain(max_datagrams=BATCH) == BATCH  # one call's worth, no more
    assert receiver.drain() == 2 * BATCH  # the rest waited in the socket
    assert [int.from_bytes(d, "big") for d in got] == list(range(3 * BATCH))


def test_a_refused_connected_socket_is_counted_not_raised() -> None:
    closed = _bound(socket.AF_INET, "127.0.0.1")
    addr = closed.getsockname()
    closed.close()  # nobody listens there now: the kernel answers ICMP port unreachable
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx.setblocking(False)
    tx.connect(addr)
    tx.send(b"anyone?")
    receiver = BatchReceiver(tx, lambda data, addr: None)
    for _ in range(100):  # the ICMP answer arrives asynchronously
        receiver.drain()
        if receiver.errors:
            break
        time.sleep(0.01)
    assert receiver.errors == 1
    tx.close()
