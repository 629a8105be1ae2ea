"""How many datagrams the event loop reads while another thread keeps the GIL busy, as a
ratio measured in the same run: the link's BatchReceiver (recvmmsg, GIL held) against
asyncio's own datagram transport (one recvfrom per datagram, as the links used before).

A sender process floods 1472-byte datagrams at full speed for `--seconds`; the receiving
process runs a thread of pure-Python work (as the engine thread decoding frames) beside its
event loop. The figure is the share of the sent datagrams each reader got (the rest the
kernel dropped when its receive buffer overflowed), and the rate it read them at. The sender
is far faster than any real link (loopback): the rates are what each reader can drain.

    .venv/bin/python benchmarks/bench_udp_read.py [--seconds 3] [--repeat 2]
"""

from __future__ import annotations

import argparse
import asyncio
import multiprocessing as mp
import socket
import threading
import time
from typing import Any

from bridges.links import UDP_RECV_BUFFER_BYTES, open_link


def flood(port: int, seconds: float, out: Any) -> None:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    payload, sent, end = b"\xfd" * 1472, 0, time.monotonic() + seconds
    while time.monotonic() < end:
        for _ in range(64):
            try:
                sock.sendto(payload, ("127.0.0.1", port))
                sent += 1
            except OSError:
                pass
    out.put(sent)


def busy(stop: threading.Event) -> None:
    """Pure-Python work holding the GIL between switch intervals, as a decoding engine."""
    x = 0
    while not stop.is_set():
        for k in range(1000):
            x ^= k * 7


class _Counting(asyncio.DatagramProtocol):
    def __init__(self) -> None:
        self.n = 0

    def connection_made(self, transport: Any) -> None:
        transport.get_extra_info("socket").setsockopt(
            socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RECV_BUFFER_BYTES
        )

    def datagram_received(self, data: bytes, addr: Any) -> None:
        self.n += 1


async def receive(kind: str, seconds: float) -> tuple[int, int]:
    loop = asyncio.get_running_loop()
    got = [0]
    if kind == "asyncio":
        proto = _Counting()
        transport, _ = await loop.create_datagram_endpoint(
            lambda: proto, local_addr=("127.0.0.1", 0)
        )
        port = transport.get_extra_info("sockname")[1]
    else:

        def count(data: bytes, link: str, peer: Any) -> None:
            got[0] += 1

        link = await open_link("udpin:127.0.0.1:0", count)
        port = link.local_address[1]
    out: Any = mp.get_context("spawn").Queue()
    sender = mp.get_context("spawn").Process(target=flood, args=(port, seconds, out))
    stop = threading.Event()
    worker = threading.Thread(target=busy, args=(stop,), daemon=True)
    worker.start()
    sender.start()
    sent = await loop.run_in_executor(None, out.get)
    await asyncio.sleep(0.5)  # what the buffer still holds
    stop.set()
    sender.join()
    if kind == "asyncio":
        transport.close()
        return proto.n, sent
    await link.close()
    return got[0], sent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    share: dict[str, list[float]] = {"asyncio": [], "link": []}
    for _ in range(args.repeat):
        for kind in share:
            got, sent = asyncio.run(receive(kind, args.seconds))
            share[kind].append(got / max(sent, 1))
            print(
                f"{kind:8s} read {got:7d} of {sent:7d} datagrams ({100 * got / sent:.1f}%), "
                f"{got / args.seconds / 1e3:.1f}k/s"
            )
    a, b = max(share["asyncio"]), max(share["link"])
    print(f"best share read: asyncio transport {100 * a:.1f}%, link {100 * b:.1f}%: {b / a:.2f}x")


if __name__ == "__main__":
    main()
