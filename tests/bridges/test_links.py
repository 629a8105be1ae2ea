"""Real loopback links: UDP, TCP and a pty pair carry the emulator's reports to the bridge."""

import asyncio
import os
import socket
import time
import tty

import pytest

from bridges.emulator import EmulatorConfig, Swarm, run_emulator
from bridges.errors import LinkError
from bridges.ingest import Ingest, IngestConfig
from bridges.links import (
    WRITE_BUFFER_CAP_BYTES,
    Peer,
    _Stream,
    is_stream_link,
    open_link,
    parse_url,
)
from dcl_gcs.events import RangeReport, VehicleSeen

KEY = bytes(range(32))


@pytest.mark.parametrize(
    "url",
    [
        "udpin:127.0.0.1",
        "udpout:127.0.0.1:99999",
        "tcp::80",
        "bogus",
        "ttyUSB0:57600",
        "/dev/ttyUSB0:12345",
        "tcpin:127.0.0.1:x",
    ],
)
def test_bad_connection_strings_are_clear_errors(url):
    with pytest.raises(LinkError, match="connection string"):
        parse_url(url)


def test_good_connection_strings_parse():
    assert parse_url("udpin:0.0.0.0:14550").kind == "udpin"
    assert parse_url("udp:127.0.0.1:14550").kind == "udpin"
    assert parse_url("tcp:127.0.0.1:5760").port == 5760
    s = parse_url("/dev/ttyACM0:115200")
    assert (s.kind, s.device, s.baud) == ("serial", "/dev/ttyACM0", 115200)


async def _deliver(config: EmulatorConfig, duration_s: float, ingest: Ingest, server: str):
    """Run the emulator against a bridge listening on `server`; returns emulator stats."""
    events: list = []

    def on_data(data: bytes, name: str, peer: Peer) -> None:
        feed = ingest.feed if link.datagram else ingest.feed_stream
        events.extend(feed(data, time.monotonic_ns(), name, peer).events)

    link = await open_link(server, on_data)
    host, port = link.local_address
    kind = "udpout" if server.startswith("udpin") else "tcp"
    stats = await run_emulator(config, f"{kind}:{host}:{port}", asyncio.Event(), duration_s)
    await asyncio.sleep(0.1)
    await link.close()
    return stats, events


def _count(events, kind):
    return sum(isinstance(e, kind) for e in events)


def test_udp_delivers_every_heartbeat_and_range_with_zero_loss():
    cfg = EmulatorConfig(robots=16, radius_m=0.5, rate_hz=20, heartbeat_hz=5, seed=1)
    ing = Ingest()
    stats, events = asyncio.run(_deliver(cfg, 0.6, ing, "udpin:127.0.0.1:0"))
    assert _count(events, RangeReport) == stats.ranges > 0
    assert _count(events, VehicleSeen) == stats.heartbeats
    s = ing.stats(0)
    assert s.lost == 0 and s.rejected == {}
    assert len(s.vehicles) == 16


def test_udp_drop_pattern_shows_up_as_exactly_that_loss():
    cfg = EmulatorConfig(robots=16, radius_m=0.5, rate_hz=20, loss_pct=20, seed=2)
    ing = Ingest()
    stats, _ = asyncio.run(_deliver(cfg, 0.6, ing, "udpin:127.0.0.1:0"))
    assert stats.dropped > 0
    lost = {v.system_id: v.lost for v in ing.vehicles(0)}
    assert lost == {sid: stats.dropped_by_system[sid] for sid in lost}
    assert sum(lost.values()) == stats.dropped


def test_tcp_link_carries_reports_end_to_end():
    cfg = EmulatorConfig(robots=9, radius_m=0.6, rate_hz=20, seed=3)
    ing = Ingest()
    stats, events = asyncio.run(_deliver(cfg, 0.5, ing, "tcpin:127.0.0.1:0"))
    assert _count(events, RangeReport) == stats.ranges > 0
    assert ing.stats(0).lost == 0


def test_serial_link_over_a_pty_pair_carries_reports_end_to_end():
    master, slave = os.openpty()
    tty.setraw(master)
    slave_name = os.ttyname(slave)
    frames = [
        dg.data for dg in Swarm(EmulatorConfig(robots=9, radius_m=0.6, seed=4)).datagrams(0.3)
    ]
    sent_ranges = sum(
        1
        for data in frames
        for e in Ingest().feed(data, 0, "x").events
        if isinstance(e, RangeReport)
    )

    async def go():
        ing = Ingest()
        events: list = []
        link = await open_link(
            f"{slave_name}:115200",
            lambda d, n, p: events.extend(ing.feed_stream(d, 0, n, p).events),
        )
        assert link.datagram is False
        with pytest.raises(LinkError, match="no local address"):
            _ = link.local_address
        for data in frames:
            os.write(master, data)
            await asyncio.sleep(0)
        for _ in range(200):
            if _count(events, RangeReport) >= sent_ranges:
                break
            await asyncio.sleep(0.01)
        link.send(b"\xfd ping")  # and the other way: what the bridge sends comes out
        await asyncio.sleep(0.05)
        echoed = os.read(master, 100)
        await link.close()
        return ing, events, echoed

    try:
        ing, events, echoed = asyncio.run(go())
    finally:
        os.close(master)
        os.close(slave)
    assert _count(events, RangeReport) == sent_ranges > 0
    assert echoed == b"\xfd ping"
    assert ing.stats(0).lost == 0


def test_corrupted_datagrams_interleaved_with_valid_ones_lose_no_valid_frame():
    import numpy as np

    rng = np.random.default_rng(5)
    dgs = [dg.data for dg in Swarm(EmulatorConfig(robots=9, radius_m=0.6, seed=5)).datagrams(0.5)]
    junk = []
    for d in dgs:
        b = bytearray(d)
        b[int(rng.integers(0, len(b)))] ^= 0xFF  # one flipped byte
        junk.append(bytes(b))
        junk.append(rng.bytes(int(rng.integers(1, 200))))

    async def go():
        ing = Ingest()
        events: list = []
        link = await open_link(
            "udpin:127.0.0.1:0", lambda d, n, p: events.extend(ing.feed(d, 0, n).events)
        )
        host, port = link.local_address
        out = await open_link(f"udpout:{host}:{port}", lambda d, n, p: None)
        for good, bad1, bad2 in zip(dgs, junk[::2], junk[1::2], strict=True):
            out.send(bad1)
            out.send(good)
            out.send(bad2)
            await asyncio.sleep(0)
        await asyncio.sleep(0.1)
        await out.close()
        await link.close()
        return ing, events

    ing, events = asyncio.run(go())
    expected = sum(
        1 for d in dgs for e in Ingest().feed(d, 0, "x").events if isinstance(e, RangeReport)
    )
    assert _count(events, RangeReport) >= expected
    assert ing.stats(0).as_dict()["rejected"].get("bad_crc", 0) > 0


def test_signed_emulator_is_accepted_with_the_right_key_only():
    cfg = EmulatorConfig(robots=9, radius_m=0.6, rate_hz=20, seed=6, signing_key=KEY)
    good, bad = Ingest(IngestConfig(signing_key=KEY)), Ingest(IngestConfig(signing_key=bytes(32)))
    stats, events = asyncio.run(_deliver(cfg, 0.4, good, "udpin:127.0.0.1:0"))
    assert _count(events, RangeReport) == stats.ranges > 0
    assert good.stats(0).as_dict()["rejected"] == {}
    _, events = asyncio.run(_deliver(cfg, 0.3, bad, "udpin:127.0.0.1:0"))
    assert events == []
    assert bad.stats(0).as_dict()["rejected"]["bad_signature"] > 0
    unsigned = Ingest(IngestConfig(signing_key=KEY))
    _, events = asyncio.run(
        _deliver(EmulatorConfig(robots=9, radius_m=0.6, seed=6), 0.3, unsigned, "udpin:127.0.0.1:0")
    )
    assert events == [] and unsigned.stats(0).as_dict()["rejected"]["unsigned"] > 0


def test_opening_a_missing_serial_device_is_a_link_error():
    async def go():
        await open_link("/dev/does-not-exist:57600", lambda d, n, p: None)

    with pytest.raises(LinkError, match="cannot open"):
        asyncio.run(go())


@pytest.mark.parametrize(
    ("url", "stream"),
    [
        ("udpin:0.0.0.0:14550", False),
        ("udp:0.0.0.0:14550", False),
        ("udpout:10.0.0.1:14550", False),
        ("tcp:127.0.0.1:5760", True),
        ("tcpin:0.0.0.0:5760", True),
        ("/dev/ttyUSB0:57600", True),
    ],
)
def test_is_stream_link_tells_streams_from_datagrams(url, stream):
    assert is_stream_link(url) is stream


def _range_frames(system_id: int, target: int, n: int) -> list[bytes]:
    from bridges.mavlink import packer

    mav = packer(system_id)
    out = []
    for k in range(n):
        out.append(mav.dcl_range_encode(k, 1.0 + 0.001 * k, 0.01, target, 1).pack(mav))
        mav.seq = (mav.seq + 1) & 0xFF
    return out


def test_two_tcpin_clients_splitting_frames_lose_nothing():
    """Issue 11: with one shared buffer, two honest clients got 511 of 1,000 frames through."""

    async def go():
        ing = Ingest()
        events: list = []
        peers: set = set()

        def on_data(data: bytes, name: str, peer: Peer) -> None:
            peers.add(peer)
            events.extend(ing.feed_stream(data, 0, name, peer).events)

        link = await open_link(
            "tcpin:127.0.0.1:0", on_data, lambda name, peer: ing.forget(name, peer)
        )
        host, port = link.local_address
        (_, wa), (_, wb) = [await asyncio.open_connection(host, port) for _ in range(2)]
        fa, fb = _range_frames(2, 3, 500), _range_frames(3, 2, 500)
        for x, y in zip(fa, fb, strict=True):
            for w, part in ((wa, x[:7]), (wb, y[:13]), (wa, x[7:]), (wb, y[13:])):
                w.write(part)
                await w.drain()
                await asyncio.sleep(0)
        for _ in range(300):
            if len(events) >= 1000:
                break
            await asyncio.sleep(0.01)
        for w in (wa, wb):
            w.close()
        await link.close()
        return ing, events, peers

    ing, events, peers = asyncio.run(go())
    assert len(events) == 1000 and len(peers) == 2
    assert ing.stats(0).rejected == {}


def test_a_tcp_client_that_never_reads_gets_a_bounded_buffer_and_drops_are_counted():
    async def go():
        link = await open_link("tcpin:127.0.0.1:0", lambda d, n, p: None)
        assert isinstance(link, _Stream)  # its connections and their buffers, looked into
        host, port = link.local_address
        _reader, writer = await asyncio.open_connection(host, port)
        sock = writer.get_extra_info("socket")
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # and never read
        for _ in range(50):
            if link.peers:
                break
            await asyncio.sleep(0.01)
        frame = bytes(1000)
        sent = 0
        for _ in range(20):  # 20 MB offered, in rounds that let the loop write
            for _ in range(1000):
                link.send(frame)
                sent += len(frame)
            await asyncio.sleep(0)
        (conn,) = link.peers
        queued = link._writers[conn].transport.get_write_buffer_size()
        dropped = link.dropped_bytes
        writer.close()
        await link.close()
        return sent, queued, dropped, link.dropped_frames

    sent, queued, dropped, frames = asyncio.run(go())
    assert queued <= WRITE_BUFFER_CAP_BYTES
    assert (
        dropped >= sent - WRITE_BUFFER_CAP_BYTES - 8 * 1024 * 1024
    )  # socket buffers hold the rest
    assert frames == dropped // 1000 > 0


def test_udpin_answers_only_with_send_to_the_peer_it_names():
    async def go():
        got: list = []
        link = await open_link("udpin:127.0.0.1:0", lambda d, n, p: got.append(p))
        host, port = link.local_address
        a = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for s_ in (a, b):
            s_.setblocking(False)
            s_.sendto(b"hello", (host, port))
        for _ in range(100):
            if len(got) == 2:
                break
            await asyncio.sleep(0.01)
        link.send(b"to everyone?")  # no: a udpin link has no one remote
        link.send_to(b"to a", a.getsockname())
        await asyncio.sleep(0.05)
        out: list[bytes | None] = []  # None: nothing came
        for s_ in (a, b):
            try:
                out.append(s_.recv(100))
            except BlockingIOError:
                out.append(None)
            s_.close()
        await link.close()
        return got, out, link.dropped_frames

    got, out, dropped = asyncio.run(go())
    assert len(set(got)) == 2
    assert out == [b"to a", None] and dropped == 1


def test_tcpin_send_to_reaches_only_the_connection_it_names():
    async def go():
        peers: list = []
        link = await open_link("tcpin:127.0.0.1:0", lambda d, n, p: peers.append(p))
        assert isinstance(link, _Stream)  # its open connections, looked into
        host, port = link.local_address
        (ra, wa), (rb, wb) = [await asyncio.open_connection(host, port) for _ in range(2)]
        wa.write(b"a")
        await wa.drain()
        for _ in range(100):
            if peers and len(link.peers) == 2:
                break
            await asyncio.sleep(0.01)
        link.send_to(b"only a", peers[0])
        link.send_to(b"nobody", 10**9)  # a connection that does not exist: counted
        got_a = await asyncio.wait_for(ra.read(100), 2.0)
        try:
            got_b = await asyncio.wait_for(rb.read(100), 0.2)
        except TimeoutError:
            got_b = b""
        errors = link.send_errors
        for w in (wa, wb):
            w.close()
        await link.close()
        return got_a, got_b, errors

    got_a, got_b, errors = asyncio.run(go())
    assert (got_a, got_b, errors) == (b"only a", b"", 1)
