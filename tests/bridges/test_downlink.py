"""Estimates go back as VISION_POSITION_ESTIMATE frames any MAVLink parser reads, each to
its own vehicle only (issue 11: no reflector, no misrouting, signed when signing is on)."""

import asyncio
import math
import socket
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common

from bridges.downlink import Downlink, encode_estimate
from bridges.ingest import Ingest, IngestConfig
from bridges.links import Peer, open_link
from bridges.mavlink import packer


def test_estimate_frame_decodes_with_stock_pymavlink():
    mav = common.MAVLink(None, 1, 1)
    msg = mav.parse_buffer(encode_estimate(1.5, -2.25, 3_000_000_000))[0]
    assert msg.get_type() == "VISION_POSITION_ESTIMATE"
    assert (msg.x, msg.y, msg.z, msg.usec) == (1.5, -2.25, 0.0, 3_000_000)
    assert math.isnan(msg.covariance[0])
    assert msg.get_srcSystem() == 255


# -- routing: each vehicle its own estimate, where it was heard (issue 11) -----------------


S = 1_000_000_000
KEY = bytes(range(32))


def _heartbeat(system_id: int, key: bytes | None = None, timestamp: int = 10_000) -> bytes:
    mav = packer(system_id, 1, key, 0, timestamp)
    return mav.heartbeat_encode(10, 0, 0, 0, 4, 3).pack(mav)


def _estimate(*ids: int) -> dict[int, tuple[float, float, float]]:
    return {i: (float(i), -float(i), 0.5) for i in ids}


def _decode(frame: bytes, key: bytes | None = None):
    mav = common.MAVLink(None, 1, 1)
    if key is not None:
        mav.signing.secret_key = key
    return mav.parse_buffer(frame)[0]


def test_each_vehicle_gets_only_its_own_estimate_on_its_own_peer():
    ing = Ingest()
    ing.feed(_heartbeat(2), 0, "udpin:a", ("10.0.0.2", 14550))
    ing.feed(_heartbeat(3), 0, "udpin:a", ("10.0.0.3", 14550))
    ing.feed_stream(_heartbeat(4), 0, "tcpin:b", 17)
    out = Downlink(ing).frames(_estimate(2, 3, 4, 9), S)  # 9 was never heard
    assert [(link, peer) for link, peer, _ in out] == [
        ("udpin:a", ("10.0.0.2", 14550)),
        ("udpin:a", ("10.0.0.3", 14550)),
        ("tcpin:b", 17),
    ]
    xs = [_decode(frame).x for _, _, frame in out]
    assert xs == [2.0, 3.0, 4.0]
    assert _decode(out[0][2]).get_srcSystem() == 255


def test_a_route_follows_the_vehicle_and_expires_when_it_is_down():
    ing = Ingest(IngestConfig(down_after_s=5.0))
    dl = Downlink(ing)
    ing.feed(_heartbeat(2), 0, "udpin:a", ("10.0.0.2", 1))
    ing.feed(_heartbeat(2), 1 * S, "udpin:a", ("10.0.0.2", 2))  # it moved port
    assert [p for _, p, _ in dl.frames(_estimate(2), 2 * S)] == [("10.0.0.2", 2)]
    assert dl.frames(_estimate(2), 6 * S + 1) == []
    assert dl.unroutable == 1 and ing.stats(7 * S).routes == 0


def test_routes_are_capped():
    ing = Ingest(IngestConfig(max_routes=3))
    for sid in range(1, 8):
        ing.feed(_heartbeat(sid), sid, "u", ("h", sid))
    assert sorted(ing.routes(10)) == [5, 6, 7]


def test_junk_and_unsigned_frames_never_make_a_route():
    ing = Ingest(IngestConfig(signing_key=KEY))
    rng = np.random.default_rng(3)
    for k in range(3000):
        ing.feed(rng.bytes(int(rng.integers(1, 64))), k, "u", ("10.9.0.1", k))
    ing.feed(_heartbeat(5), 3000, "u", ("10.9.9.9", 1))  # CRC-valid, unsigned
    ing.feed(_heartbeat(6, bytes(32)), 3001, "u", ("10.9.9.9", 2))  # wrong key
    assert ing.routes(3002) == {}
    assert Downlink(ing, KEY).frames(_estimate(5, 6), 3002) == []
    ing.feed(_heartbeat(7, KEY), 3003, "u", ("10.9.9.9", 3))
    assert list(ing.routes(3004)) == [7]


def test_signed_downlink_frames_pass_a_receiver_checking_signatures():
    ing = Ingest()
    ing.feed(_heartbeat(2), 0, "a", ("h", 1))
    ing.feed(_heartbeat(3), 0, "b", ("h", 2))
    dl = Downlink(ing, KEY)
    rx = common.MAVLink(None, 1, 1)
    rx.robust_parsing = True
    rx.signing.secret_key = KEY  # unsigned and replayed frames come back as BAD_DATA
    got: list[Any] = []  # pymavlink messages
    for k in range(5):
        for _, _, frame in dl.frames(_estimate(2, 3), S + k):  # the same clock tick too
            got += rx.parse_buffer(frame) or []
    assert [m.get_type() for m in got] == ["VISION_POSITION_ESTIMATE"] * 10
    assert rx.signing.badsig_count == 0 and rx.signing.goodsig_count == 10
    unsigned = encode_estimate(0.0, 0.0, 0)
    assert rx.parse_buffer(unsigned)[0].get_type() == "BAD_DATA"


def test_3000_junk_udp_sources_add_zero_downlink_frames():
    """The reflector attack on real sockets: 3,000 sources send junk to a udpin link while
    one real vehicle sends a valid frame; only that vehicle receives anything back."""

    async def go() -> tuple[int, int, list[bytes]]:
        ing = Ingest()

        def on_data(data: bytes, link_name: str, peer: Peer) -> None:
            ing.feed(data, 0, link_name, peer)

        link = await open_link("udpin:127.0.0.1:0", on_data)
        host, port = link.local_address
        junk = []
        for k in range(3000):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.setblocking(False)
            s.sendto(bytes([k & 0xFF]) + b"\xfd junk", (host, port))
            junk.append(s)
            if k % 100 == 0:
                await asyncio.sleep(0)
        vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        vehicle.setblocking(False)
        vehicle.sendto(_heartbeat(2), (host, port))
        for _ in range(200):
            await asyncio.sleep(0.01)
            if ing.route(2, 0) is not None and ing.stats(0).links[0].reads >= 3001:
                break
        dl = Downlink(ing)
        frames = 0
        for _tick in range(10):
            for _name, peer, frame in dl.frames(_estimate(*range(1, 26)), 0):
                link.send_to(frame, peer)
                frames += 1
        link.send(b"broadcast?")  # udpin has no one remote: goes nowhere
        await asyncio.sleep(0.05)
        got_junk = 0
        for s in junk:
            try:
                while s.recv(2048):
                    got_junk += 1
            except BlockingIOError:
                pass
            s.close()
        got = []
        try:
            while True:
                got.append(vehicle.recv(2048))
        except BlockingIOError:
            pass
        vehicle.close()
        await link.close()
        return frames, got_junk, got

    frames, got_junk, got = asyncio.run(go())
    assert got_junk == 0
    assert frames == 10 and len(got) == 10
    assert {_decode(g).x for g in got} == {2.0}
