"""Ingest: events out of MAVLink bytes, every bad input counted by kind, never raised."""

import math
import os

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bridges.codec import failed_budget
from bridges.ingest import Ingest, IngestConfig
from bridges.links import Link
from bridges.mavlink import dialect, packer
from dcl_gcs.errors import ConfigError
from dcl_gcs.events import Event, RangeReport, TruthSample, VehicleSeen

S = 1_000_000_000


def _ranges(events: tuple[Event, ...]) -> list[RangeReport]:
    """events, all of them RangeReports (asserted)."""
    ranges = [e for e in events if isinstance(e, RangeReport)]
    assert len(ranges) == len(events)
    return ranges


class Sender:
    """One vehicle packing frames with advancing sequence numbers."""

    def __init__(self, system_id: int, key: bytes | None = None, timestamp: int = 1000) -> None:
        self.mav = packer(system_id, 1, key, 0, timestamp)

    def pack(self, msg) -> bytes:
        b = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        return b

    def heartbeat(self, mav_type: int) -> bytes:
        return self.pack(self.mav.heartbeat_encode(mav_type, 0, 0, 0, 4, 3))

    def range(self, target: int, dist: float, std: float = 0.01) -> bytes:
        return self.pack(self.mav.dcl_range_encode(0, dist, std, target, 1))

    def altitude(self, alt_m: float) -> bytes:
        return self.pack(self.mav.altitude_encode(0, alt_m, 0.0, alt_m, alt_m, 0.0, 0.0))


def test_heartbeat_and_range_become_domain_events():
    d = dialect()
    ugv, uav = Sender(2), Sender(1)
    ing = Ingest()
    ev = ing.feed(ugv.heartbeat(d.MAV_TYPE_GROUND_ROVER) + ugv.range(3, 0.5), 10, "udp:a").events
    ev += ing.feed(uav.heartbeat(d.MAV_TYPE_QUADROTOR), 20, "udp:a").events
    assert ev[0] == VehicleSeen(10, 2, False, "udp:a")
    assert isinstance(ev[1], RangeReport)
    assert (ev[1].t_ns, ev[1].source_id, ev[1].target_id, ev[1].link) == (10, 2, 3, "udp:a")
    assert ev[1].range_m == pytest.approx(0.5) and ev[1].std_m == pytest.approx(0.01)
    assert ev[2] == VehicleSeen(20, 1, True, "udp:a")
    assert [v.is_uav for v in ing.vehicles(30)] == [True, False]


@pytest.mark.parametrize(
    ("target", "dist", "std", "kind"),
    [
        (3, math.nan, 0.1, "non_finite"),
        (3, math.inf, 0.1, "non_finite"),
        (3, -1.0, 0.1, "negative"),
        (3, 1e7, 0.1, "absurd"),
        (2, 1.0, 0.1, "self_range"),
        (3, 1.0, -0.5, "bad_std"),
        (0, 1.0, 0.1, "bad_target"),
    ],
)
def test_unusable_ranges_are_counted_by_kind_and_never_emitted(target, dist, std, kind):
    s = Sender(2)
    ing = Ingest()
    ev = _ranges(ing.feed(s.range(target, dist, std) + s.range(3, 0.7), 5, "l").events)
    assert len(ev) == 1 and ev[0].range_m == pytest.approx(0.7)
    st_ = ing.stats(5)
    assert st_.rejected == {kind: 1}
    assert st_.vehicles[0].rejected == {kind: 1}


def test_bad_crc_and_unknown_ids_are_counted_and_the_rest_survives():
    s = Sender(2)
    good = s.range(3, 1.0)
    bad = bytearray(s.range(3, 2.0))
    bad[-1] ^= 0xFF
    unknown = bytearray(s.range(3, 3.0))
    unknown[7:10] = (59999).to_bytes(3, "little")  # an id nobody defines
    ing = Ingest()
    ev = _ranges(ing.feed(good + bytes(bad) + bytes(unknown) + good, 1, "l").events)
    assert [e.range_m for e in ev] == pytest.approx([1.0, 1.0])
    st_ = ing.stats(1)
    assert st_.rejected["bad_crc"] >= 1
    assert st_.rejected["unknown_message"] >= 1
    assert st_.links[0].crc_errors >= 1
    assert st_.vehicles[0].crc_errors >= 1


def test_loss_is_counted_per_vehicle_from_sequence_gaps():
    a, b = Sender(2), Sender(3)
    ing = Ingest()
    for k in range(20):
        fa, fb = a.range(3, 1.0), b.range(2, 1.0)
        if k % 4 != 1:  # drop 1 in 4 of a's frames (not the first or last)
            ing.feed(fa, k * S // 10, "l")
        ing.feed(fb, k * S // 10, "l")
    v = {x.system_id: x for x in ing.vehicles(2 * S)}
    assert (v[2].packets, v[2].lost, v[2].loss_pct) == (15, 5, 25.0)
    assert (v[3].packets, v[3].lost) == (20, 0)


def test_a_vehicle_is_down_after_silence_and_up_again_when_heard():
    d = dialect()
    s = Sender(4)
    ing = Ingest(IngestConfig(down_after_s=5.0))
    ing.feed(s.heartbeat(d.MAV_TYPE_GROUND_ROVER), 0, "l")
    assert ing.vehicles(5 * S)[0].up is True
    assert ing.vehicles(5 * S + 1)[0].up is False
    assert ing.stats(6 * S).vehicles_up == 0
    ing.feed(s.heartbeat(d.MAV_TYPE_GROUND_ROVER), 7 * S, "l")
    v = ing.vehicles(7 * S)[0]
    assert v.up is True and v.last_seen_s == 0.0
    with pytest.raises(ConfigError):
        IngestConfig(down_after_s=0)


def test_slant_ranges_become_horizontal_with_the_reported_altitudes():
    d = dialect()
    uav, ugv = Sender(1), Sender(2)
    ing = Ingest()
    ing.feed(uav.heartbeat(d.MAV_TYPE_QUADROTOR) + uav.altitude(3.0), 0, "l")
    ev = _ranges(ing.feed(uav.range(2, 5.0, 0.1), 1, "l").events)
    assert ev[0].range_m == pytest.approx(4.0)
    assert ev[0].std_m == pytest.approx(0.1 * 5.0 / 4.0)
    # the robot's own altitude (LOCAL_POSITION_NED is z down) counts too
    ing.feed(ugv.pack(ugv.mav.local_position_ned_encode(0, 0, 0, -1.0, 0, 0, 0)), 2, "l")
    ev = _ranges(ing.feed(uav.range(2, math.hypot(2.0, 2.0), 0.0), 3, "l").events)
    assert ev[0].range_m == pytest.approx(2.0, abs=1e-5)
    gpi = uav.mav.global_position_int_encode(0, 0, 0, 0, 1000, 0, 0, 0, 0)
    ing.feed(uav.pack(gpi), 4, "l")  # relative_alt 1000 mm: level with the robot
    ev = _ranges(ing.feed(uav.range(2, 2.5, 0.0), 5, "l").events)
    assert ev[0].range_m == pytest.approx(2.5)


def test_truth_is_its_own_event_from_its_own_sender():
    t = Sender(250)
    ing = Ingest()
    ev = ing.feed(t.pack(t.mav.dcl_ground_truth_encode(0, 0.25, 0.5, 0.0, 7)), 9, "l").events
    assert ev == (TruthSample(9, 7, 0.25, 0.5),)
    st_ = ing.stats(9)
    assert st_.vehicles == () and st_.truth_sources[0].system_id == 250


KEY = bytes(range(32))


def test_signing_accepts_the_right_key_and_rejects_the_rest_by_kind():
    ing = Ingest(IngestConfig(signing_key=KEY))
    good = Sender(2, KEY, timestamp=10_000)
    wrong = Sender(3, os.urandom(32), timestamp=10_000)
    plain = Sender(4)
    f1 = good.range(5, 1.0)
    assert len(ing.feed(f1, 1, "l").events) == 1
    assert ing.feed(wrong.range(5, 1.0), 2, "l").events == ()
    assert ing.feed(plain.range(5, 1.0), 3, "l").events == ()
    assert ing.feed(f1, 4, "l").events == ()  # the same frame again: a replay
    assert len(ing.feed(good.range(5, 2.0), 5, "l").events) == 1
    st_ = ing.stats(5)
    assert st_.rejected == {"bad_signature": 1, "unsigned": 1, "replayed": 1}
    v = {x.system_id: x for x in st_.vehicles}
    assert v[2].signing_accepted == 2 and v[2].signing_rejected == 1


def test_an_old_new_stream_is_a_replay():
    ing = Ingest(IngestConfig(signing_key=KEY))
    ing.feed(Sender(2, KEY, timestamp=100 * 60 * 100_000).range(5, 1.0), 1, "l")
    stale = Sender(3, KEY, timestamp=1000)  # a stream starting an hour behind
    assert ing.feed(stale.range(5, 1.0), 2, "l").events == ()
    assert ing.stats(2).rejected == {"replayed": 1}


def test_stream_feeding_reassembles_frames_split_anywhere():
    s = Sender(2)
    data = b"".join(s.range(3, 0.1 * k) for k in range(1, 6))
    for cut in (1, 7, 29, 31, 100):
        ing = Ingest()
        ev: list[RangeReport] = []
        for i in range(0, len(data), cut):
            ev += _ranges(ing.feed_stream(data[i : i + cut], i, "tcp").events)
        assert [round(e.range_m, 3) for e in ev] == [0.1, 0.2, 0.3, 0.4, 0.5]


def test_same_bytes_same_times_give_the_same_events_and_stats():
    from bridges.emulator import EmulatorConfig, Swarm

    dgs = list(
        Swarm(EmulatorConfig(robots=16, loss_pct=10, noise_std_m=0.02, seed=4)).datagrams(1.0)
    )
    runs = []
    for _ in range(2):
        ing = Ingest()
        ev = [e for dg in dgs for e in ing.feed(dg.data, dg.t_ns, "u").events]
        runs.append((ev, ing.stats(2 * S)))
    assert runs[0] == runs[1]


@settings(max_examples=400, deadline=None)
@given(data=st.binary(max_size=600), stream=st.booleans())
def test_arbitrary_bytes_never_raise_and_never_yield_unusable_reports(data: bytes, stream: bool):
    ing = Ingest(IngestConfig(signing_key=KEY if len(data) % 2 else None))
    ev = (ing.feed_stream if stream else ing.feed)(data, 1, "fuzz")
    for e in ev.events:
        if isinstance(e, RangeReport):
            assert e.problem() is None
    assert "internal_error" not in ing.stats(1).rejected


# -- issue 11: identity, recording only what holds a frame, one tail per peer ---------------


def test_system_ids_0_and_255_are_refused_and_counted_by_kind():
    d = dialect()
    ing = Ingest()
    for sid in (0, 255):
        s = Sender(sid)
        dec = ing.feed(s.heartbeat(d.MAV_TYPE_GROUND_ROVER) + s.range(3, 1.0), 1, "l")
        assert dec.events == () and dec.valid_frames == 0
    ev = ing.feed(Sender(2).range(255, 1.0), 2, "l").events  # nor as a range target
    st_ = ing.stats(2)
    assert ev == ()
    assert st_.rejected == {"broadcast_system_id": 2, "gcs_system_id": 2, "bad_target": 1}
    assert st_.vehicles == () and ing.routes(2).keys() == {2}  # 2 sent a valid frame


def test_truth_is_believed_only_from_the_configured_truth_system():
    ing = Ingest(IngestConfig(truth_system_id=240))
    liar, truth = Sender(7), Sender(240)
    ev = ing.feed(liar.pack(liar.mav.dcl_ground_truth_encode(0, 3e38, 3e38, 0.0, 3)), 1, "l")
    assert ev.events == ()
    ev = ing.feed(truth.pack(truth.mav.dcl_ground_truth_encode(0, 1.0, 2.0, 0.0, 3)), 2, "l")
    assert ev.events == (TruthSample(2, 3, 1.0, 2.0),)
    assert ing.stats(2).rejected == {"spoofed_truth": 1}
    with pytest.raises(ConfigError):
        IngestConfig(truth_system_id=0)


def test_known_but_unused_messages_are_counted_by_type_name():
    s = Sender(2)
    ing = Ingest()
    sys_status = s.pack(s.mav.sys_status_encode(0, 0, 0, 0, 12000, -1, 50, 0, 0, 0, 0, 0, 0))
    dec = ing.feed(sys_status + sys_status + s.range(3, 1.0), 1, "l")
    assert len(dec.events) == 1 and dec.valid_frames == 3
    assert ing.stats(1).unused == {"SYS_STATUS": 2}


def test_a_heartbeat_only_vehicle_is_seen_but_has_not_ranged():
    d = dialect()
    a, b = Sender(2), Sender(3)
    ing = Ingest()
    ev = ing.feed(a.heartbeat(d.MAV_TYPE_GROUND_ROVER), 1, "l").events
    ing.feed(b.heartbeat(d.MAV_TYPE_GROUND_ROVER) + b.range(2, 1.0), 1, "l")
    assert ev == (VehicleSeen(1, 2, False, "l"),)
    assert {v.system_id: v.has_ranged for v in ing.vehicles(1)} == {2: False, 3: True}
    assert ing.vehicles(1)[0].as_dict()["has_ranged"] is False


def test_datagrams_without_a_valid_frame_are_counted_as_not_recorded():
    import numpy as np

    rng = np.random.default_rng(11)
    ing = Ingest(IngestConfig(signing_key=KEY))
    junk = [rng.bytes(200) for _ in range(50)]
    unsigned = Sender(2).range(3, 1.0)  # CRC-valid but not signed: not worth a byte of disk
    signed = Sender(4, KEY).range(3, 1.0)
    decs = [ing.feed(j, 1, "u") for j in junk] + [ing.feed(unsigned, 2, "u")]
    assert all(dec.valid_frames == 0 for dec in decs)
    good = ing.feed(b"noise" + signed, 3, "u")
    assert good.valid_frames == 1 and good.frame_bytes == b""  # a datagram is kept whole
    (link,) = ing.stats(3).links
    assert link.unrecorded_datagrams == 51
    assert link.unrecorded_bytes == 50 * 200 + len(unsigned)
    assert link.as_dict()["unrecorded_datagrams"] == 51
    assert ing.stats(3).unrecorded_bytes == link.unrecorded_bytes


def test_stream_frame_bytes_replay_to_the_same_events():
    """A recorder keeps only frame_bytes of stream chunks: re-feeding them gives the same."""
    import numpy as np

    from bridges.emulator import EmulatorConfig, Swarm

    rng = np.random.default_rng(12)
    data = b"".join(
        rng.bytes(int(rng.integers(0, 30))) + dg.data
        for dg in Swarm(EmulatorConfig(robots=9, seed=12)).datagrams(0.5)
    )
    live, replay = Ingest(), Ingest()
    live_ev: list[Event] = []
    replay_ev: list[Event] = []
    kept = 0
    i = k = 0
    while i < len(data):
        cut = int(rng.integers(1, 400))
        dec = live.feed_stream(data[i : i + cut], k, "tcpin:x", 1)
        live_ev += dec.events
        if dec.frame_bytes:
            kept += len(dec.frame_bytes)
            replay_ev += replay.feed_stream(dec.frame_bytes, k, "tcpin:x").events
        i += cut
        k += 1
    assert live_ev and replay_ev == live_ev
    assert kept < len(data)
    assert live.stats(k).links[0].unrecorded_bytes == len(data) - kept


def test_two_stream_clients_of_one_link_keep_their_own_tails():
    """Two tcpin clients that split frames at different places (issue 11: 511 of 1,000
    frames got through with one shared buffer)."""
    a, b = Sender(2), Sender(3)
    fa = [a.range(3, 0.001 * k) for k in range(500)]
    fb = [b.range(2, 0.001 * k) for k in range(500)]
    ing = Ingest()
    n = 0
    for x, y in zip(fa, fb, strict=True):
        n += len(ing.feed_stream(x[:7], 0, "tcpin:s", 1).events)
        n += len(ing.feed_stream(y[:13], 0, "tcpin:s", 2).events)
        n += len(ing.feed_stream(x[7:], 0, "tcpin:s", 1).events)
        n += len(ing.feed_stream(y[13:], 0, "tcpin:s", 2).events)
    assert n == 1000 and ing.stats(0).rejected == {}


def test_fake_frame_headers_are_cut_short_and_counted_and_a_frame_before_them_survives():
    s = Sender(2)
    ing = Ingest()
    dec = ing.feed(s.range(3, 1.0) + b"\xfe" * 1400, 1, "u")  # each byte a v1 header
    assert len(dec.events) == 1
    (link,) = ing.stats(1).links
    assert link.cut_short == 1 and ing.stats(1).rejected["cut_short"] == 1
    assert link.crc_errors <= failed_budget(1400 + 40)


def test_reports_are_frozen_and_json_ready_with_the_links_write_drops():
    import dataclasses
    import json

    d = dialect()
    s = Sender(2, KEY)
    ing = Ingest(IngestConfig(signing_key=KEY))
    ing.feed(s.heartbeat(d.MAV_TYPE_GROUND_ROVER) + s.range(3, 1.0), S, "udpin:x", ("h", 1))

    link = Link("udpin:x", datagram=True)
    link.dropped_frames, link.dropped_bytes = 3, 300
    rep = ing.stats(S, [link])
    with pytest.raises(dataclasses.FrozenInstanceError):
        rep.packets = 0  # type: ignore[misc]
    (report,) = rep.links
    assert (report.dropped_frames, report.dropped_bytes, report.signing_accepted) == (3, 300, 2)
    doc = json.loads(json.dumps(rep.as_dict()))
    assert doc["vehicles"][0]["link"] == "udpin:x" and doc["vehicles"][0]["has_ranged"]
    assert doc["links"][0]["dropped_bytes"] == 300 and doc["routes"] == 1


def test_a_vehicle_reports_its_own_local_position():
    from bridges.mavlink import packer as _packer

    mav = _packer(3, 1)
    ing = Ingest()
    assert ing.local_position_m(3) is None
    ing.feed(mav.local_position_ned_encode(0, 4.0, -2.5, -10.0, 0, 0, 0).pack(mav), 0, "u")
    assert ing.local_position_m(3) == (4.0, -2.5) and ing.altitude_m(3) == 10.0
