"""Real loopback links: UDP, TCP and a pty pair carry the emulator's reports to the bridge."""

import asyncio
import os
import time
import tty

import pytest

from bridges.emulator import EmulatorConfig, Swarm, run_emulator
from bridges.errors import LinkError
from bridges.ingest import Ingest, IngestConfig
from bridges.links import Peer, open_link, parse_url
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
    host, port = link.local_address  # type: ignore[attr-defined]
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
        host, port = link.local_address  # type: ignore[attr-defined]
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
