"""`Ingest.feed_batch` against `Ingest.feed` one datagram at a time: the same events, the
same accepted frames, the same stats (packets, loss, rates, rejects by kind, signing)."""

import math
import os

import numpy as np
import pytest

from bridges.codec import x25_crc
from bridges.emulator import EmulatorConfig, Swarm
from bridges.frame_batch import x25_crcs
from bridges.ingest import Decoded, Ingest, IngestConfig
from bridges.mavlink import dialect, packer
from dcl_gcs.events import RangeColumns, RangeReport

S = 1_000_000_000
KEY = bytes(range(32))


class Sender:
    def __init__(self, system_id: int, key: bytes | None = None, component_id: int = 1) -> None:
        self.mav = packer(system_id, component_id, key, 0, 1000)

    def pack(self, msg) -> bytes:
        b = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        return b

    def range(self, target: int, dist: float, std: float = 0.01, sensor: int = 1) -> bytes:
        return self.pack(self.mav.dcl_range_encode(0, dist, std, target, sensor))

    def heartbeat(self, mav_type: int) -> bytes:
        return self.pack(self.mav.heartbeat_encode(mav_type, 0, 0, 0, 4, 3))

    def altitude(self, alt_m: float) -> bytes:
        return self.pack(self.mav.altitude_encode(0, alt_m, 0.0, alt_m, alt_m, 0.0, 0.0))


def _corrupt(data: bytes, at: int) -> bytes:
    return data[:at] + bytes([data[at] ^ 0x5A]) + data[at + 1 :]


def _mixed_datagrams(rng: np.random.Generator, key: bytes | None = None) -> list[bytes]:
    """Every kind of datagram a link sees, shuffled: plain runs of ranges, heartbeats among
    them, altitudes, bad values, bad CRCs, unknown ids, noise, duplicates, gaps, refused ids,
    trimmed payloads, MAVLink 1, signed with the right and a wrong key, unsigned."""
    d = dialect()
    vehicles = [Sender(sid, key) for sid in (1, 2, 3, 4, 5)]
    stranger = Sender(9, os.urandom(32) if key else None)
    refused = Sender(255, key)
    out: list[bytes] = []
    for _ in range(60):
        v = vehicles[int(rng.integers(len(vehicles)))]
        kind = int(rng.integers(14))
        ranges = b"".join(
            v.range(int(rng.integers(1, 7)), float(rng.uniform(0.1, 3.0)))
            for _ in range(int(rng.integers(1, 6)))
        )
        if kind == 0:
            out.append(v.heartbeat(d.MAV_TYPE_QUADROTOR if v.mav.srcSystem == 1 else 10) + ranges)
        elif kind == 1:
            out.append(ranges + v.heartbeat(d.MAV_TYPE_GROUND_ROVER) + v.range(2, 1.0))
        elif kind == 2:
            out.append(v.altitude(float(rng.uniform(0.0, 2.0))) + ranges)
        elif kind == 3:  # bad values: self range, NaN, negative, absurd, bad std, target 0/255
            sid = v.mav.srcSystem
            out.append(
                v.range(sid, 1.0)
                + v.range(3, math.nan)
                + v.range(3, -1.0)
                + v.range(3, 2e4)
                + v.range(3, 1.0, math.inf)
                + v.range(0, 1.0)
                + v.range(255, 1.0)
                + ranges
            )
        elif kind == 4:
            out.append(_corrupt(ranges, 12))  # a bad CRC (in the first payload)
        elif kind == 5:
            frame = bytearray(v.range(3, 1.0))
            frame[7] = 0x33  # an unknown id
            out.append(bytes(frame) + ranges)
        elif kind == 6:
            out.append(bytes(rng.integers(0, 256, 40, dtype=np.uint8)) + ranges)  # noise first
        elif kind == 7 and out:
            out.append(out[int(rng.integers(len(out)))])  # a duplicate
        elif kind == 8:
            v.mav.seq = (v.mav.seq + int(rng.integers(1, 200))) & 0xFF  # loss, or late frames
            out.append(ranges)
        elif kind == 9:
            out.append(refused.range(3, 1.0) + refused.range(4, 1.0))
        elif kind == 10:
            out.append(v.range(3, 1.0, sensor=0) + v.range(4, 0.0, 0.0, sensor=0))  # trimmed
        elif kind == 11:
            out.append(stranger.range(3, 1.0) + stranger.range(4, 1.0))  # a wrong key
        elif kind == 12:
            out.append(Sender(6).range(3, 1.0) + ranges)  # unsigned beside signed
        else:
            out.append(ranges)
    return out


Both = tuple[Ingest, tuple[Ingest, Ingest], list[Decoded], tuple[list[Decoded], list[Decoded]]]


def _both_ways(
    datagrams: list[bytes], times: list[int], config: IngestConfig | None = None
) -> Both:
    """Each datagram fed alone, and all of them fed as one batch (per datagram and joined):
    (the one-by-one Ingest, the two batch Ingests, their results in the same order)."""
    one, many, joined = Ingest(config), Ingest(config), Ingest(config)
    links = ["udp:a" if k % 3 else "udp:b" for k in range(len(datagrams))]
    singly = [one.feed(d, t, lk) for d, t, lk in zip(datagrams, times, links, strict=True)]
    batched = many.feed_batch(datagrams, times, links)
    together = joined.feed_batch(datagrams, times, links, joined=True)
    return one, (many, joined), singly, (batched, together)


def _assert_same(
    one: Ingest,
    manys: tuple[Ingest, Ingest],
    singly: list[Decoded],
    batcheds: tuple[list[Decoded], list[Decoded]],
    now_ns: int,
) -> None:
    for many, batched in zip(manys, batcheds, strict=True):
        assert [b.valid_frames for b in batched] == [s.valid_frames for s in singly]
        assert many.stats(now_ns).as_dict() == one.stats(now_ns).as_dict()
    assert [b.events for b in batcheds[0]] == [s.events for s in singly]
    # joined: the same events in the same order, a run's ranges with its last datagram
    assert [e for b in batcheds[1] for e in b.events] == [e for s in singly for e in s.events]


@pytest.mark.parametrize("key", [None, KEY], ids=["unsigned", "signed"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_batch_gives_what_each_datagram_gives_alone(key, seed):
    rng = np.random.default_rng(seed)
    datagrams = _mixed_datagrams(rng, key)
    times = np.cumsum(rng.integers(0, S // 2, len(datagrams))).tolist()  # some 1 s apart
    config = IngestConfig(signing_key=key)
    one, many, singly, batched = _both_ways(datagrams, times, config)
    _assert_same(one, many, singly, batched, times[-1])
    st = many[0].stats(times[-1])
    assert st.packets > 0 and st.lost > 0
    assert {"bad_crc", "unknown_message", "self_range", "bad_target", "gcs_system_id"} <= set(
        st.rejected
    )
    if key is not None:
        assert {"bad_signature", "unsigned", "replayed"} <= set(st.rejected)


def test_a_vehicle_back_after_silence_counts_its_sequence_afresh_in_a_batch():
    v = Sender(2)
    datagrams = [v.range(3, 1.0), v.range(3, 1.0)]
    v.mav.seq = 100
    datagrams += [v.range(3, 1.0) + v.range(4, 1.0)]
    times = [0, S, 20 * S]  # down after 5 s
    _assert_same(*_both_ways(datagrams, times), 20 * S)


def test_the_altitude_known_when_a_datagram_came_makes_its_ranges_horizontal():
    uav, ugv = Sender(1), Sender(2)
    datagrams = [
        ugv.range(1, 5.0),
        uav.altitude(3.0),
        ugv.range(1, 5.0) + ugv.range(3, 5.0),
        uav.altitude(4.0),
        ugv.range(1, 5.0),
        ugv.range(1, 2.0),  # below the height difference: stacked
        ugv.altitude(1.0) + ugv.range(1, 5.0),
        ugv.range(1, 5.0) + ugv.altitude(0.5) + ugv.range(1, 5.0),  # it changes mid-way
    ]
    one, many, singly, batched = _both_ways(datagrams, [0, 1, 2, 3, 4, 5, 6, 7])
    _assert_same(one, many, singly, batched, 7)
    ranges = [e for e in batched[0][2].events if isinstance(e, RangeReport)]
    assert len(ranges) == len(batched[0][2].events)
    assert [round(e.range_m, 6) for e in ranges] == [4.0, 5.0]
    for config in (IngestConfig(altitude_std_m=0.1), IngestConfig(altitude_std_m=2.0)):
        _assert_same(*_both_ways(datagrams, [0, 1, 2, 3, 4, 5, 6, 7], config), 7)


def test_an_emulated_swarm_decodes_the_same_both_ways_and_as_columns():
    swarm = Swarm(
        EmulatorConfig(
            formation="random", robots=30, loss_pct=5, noise_std_m=0.02, radius_m=0.5, seed=3
        )
    )
    dgs = list(swarm.datagrams(2.0))
    datagrams, times = [g.data for g in dgs], [g.t_ns for g in dgs]
    one, many, singly, batched = _both_ways(datagrams, times)
    _assert_same(one, many, singly, batched, times[-1])
    in_columns = sum(len(p) for b in batched[0] for p in b.parts if isinstance(p, RangeColumns))
    ranges = sum(isinstance(e, RangeReport) for s in singly for e in s.events)
    assert in_columns == ranges > 0  # every vehicle's datagram took the array path
    assert many[0].stats(times[-1]).lost > 0
    n_cols = [sum(isinstance(p, RangeColumns) for b in bs for p in b.parts) for bs in batched]
    assert n_cols[1] < n_cols[0] // 2 * 1.5  # runs of datagrams on one link: one each


@pytest.mark.parametrize("width", [1, 2, 18, 27, 44])
def test_the_array_crc_is_mavlinks(width):
    rng = np.random.default_rng(width)
    rows = rng.integers(0, 256, (50, width), dtype=np.uint8)
    extra = rng.integers(0, 256, 50).astype(np.uint8)
    want = [x25_crc(r.tobytes() + bytes([int(e)])) for r, e in zip(rows, extra, strict=True)]
    assert x25_crcs(rows, extra).tolist() == want


@pytest.mark.parametrize("tail", [b"", b"noise only", b"\xfd\x09"])
def test_datagrams_without_a_frame_anywhere_in_a_batch(tail):
    v = Sender(2)
    datagrams = [tail, v.range(3, 1.0), tail, v.range(4, 1.0) + v.range(5, 1.0), tail]
    _assert_same(*_both_ways(datagrams, [0, 1, 2, 3, 4]), 4)
