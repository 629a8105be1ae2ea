"""A vehicle back after being down (a reboot restarts its sequence numbers): the sequence
gap is not counted as loss; a short gap while up still is."""

from __future__ import annotations

from bridges.ingest import Ingest
from bridges.mavlink import packer

S = 1_000_000_000


def _frames(system_id: int, n: int, seq0: int = 0) -> list[bytes]:
    mav = packer(system_id, 1)
    mav.seq = seq0
    out = []
    for _ in range(n):
        out.append(mav.dcl_range_encode(0, 1.0, 0.01, 3, 1).pack(mav))
        mav.seq = (mav.seq + 1) & 0xFF
    return out


def test_a_reboot_after_being_down_is_not_counted_as_loss() -> None:
    ing = Ingest()
    before = _frames(2, 131)  # last seq 130
    for k, f in enumerate(before):
        ing.feed(f, k * S // 100, "l")
    back_ns = 131 * S // 100 + 7 * S  # 7 s of silence: down (down_after_s = 5)
    for k, f in enumerate(_frames(2, 50)):  # rebooted: seq from 0 again
        ing.feed(f, back_ns + k * S // 100, "l")
    (v,) = ing.vehicles(back_ns + S)
    assert (v.packets, v.lost, v.out_of_order, v.ranges) == (181, 0, 0, 181)


def test_a_gap_while_up_is_still_counted_as_loss() -> None:
    ing = Ingest()
    frames = _frames(2, 40)
    for k, f in enumerate(frames):
        if k not in (10, 11, 12):
            ing.feed(f, k * S // 10, "l")  # 0.1 s apart: never down
    (v,) = ing.vehicles(4 * S)
    assert (v.packets, v.lost) == (37, 3)


def test_a_udp_link_asks_for_a_large_receive_buffer() -> None:
    import asyncio
    import socket

    from bridges.links import open_link

    async def rcvbuf() -> int:
        link = await open_link("udpin:127.0.0.1:0", lambda data, name, peer: None)
        sock = link.sock  # type: ignore[attr-defined]
        n = int(sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF))
        await link.close()
        return n

    assert asyncio.run(rcvbuf()) > 1024 * 1024  # the default is about 200 KiB
