"""Ingest of gateway batches: ranges between 32-bit node ids, each bad entry counted."""

import math

import pytest

from bridges.ingest import Ingest, robot_id
from bridges.mavlink import dialect, packer
from dcl_gcs.events import Event, RangeReport, TruthSample

S = 1_000_000_000
PAD = 12


def _batch(mav, entries, age_us=None, count=None) -> bytes:
    """A DCL_RANGE_BATCH of (source node, target node, range, std) entries."""
    c = len(entries)
    src = [e[0] for e in entries] + [0] * (PAD - c)
    dst = [e[1] for e in entries] + [0] * (PAD - c)
    z = [e[2] for e in entries] + [0.0] * (PAD - c)
    std = [e[3] for e in entries] + [0.0] * (PAD - c)
    ages = (age_us or [0] * c) + [0] * (PAD - c)
    msg = mav.dcl_range_batch_encode(0, ages, src, dst, z, std, c if count is None else count, 1)
    buf = msg.pack(mav)
    mav.seq = (mav.seq + 1) & 0xFF
    return buf


def _ranges(events: tuple[Event, ...]) -> list[RangeReport]:
    """events, all of them RangeReports (asserted)."""
    ranges = [e for e in events if isinstance(e, RangeReport)]
    assert len(ranges) == len(events)
    return ranges


def test_a_batch_becomes_one_report_per_entry_with_node_ids_and_ages():
    gw = packer(200)
    ing = Ingest()
    big = 4_000_000_000
    ev = _ranges(
        ing.feed(
            _batch(gw, [(1000, big, 1.5, 0.02), (big, 7, 2.0, 0.05)], age_us=[0, 250]), 10 * S, "g"
        ).events
    )
    assert [(e.t_ns, e.source_id, e.target_id, e.range_m, e.link) for e in ev] == [
        (10 * S, 1000, big, 1.5, "g"),
        (10 * S - 250_000, big, 7, 2.0, "g"),
    ]
    assert [e.std_m for e in ev] == pytest.approx([0.02, 0.05])  # float32 on the wire
    st = ing.stats(10 * S)
    assert st.vehicles == ()  # a gateway is not a robot
    assert st.rejected == {}
    assert robot_id(big) == big


def test_bad_entries_are_counted_by_kind_and_the_good_ones_kept():
    gw = packer(201)
    ing = Ingest()
    entries = [
        (5, 6, 1.0, 0.1),
        (5, 5, 1.0, 0.1),  # self range
        (0, 6, 1.0, 0.1),  # node 0
        (5, 6, math.nan, 0.1),
        (5, 6, -1.0, 0.1),
        (5, 6, 1.0, math.inf),
        (8, 9, 2.0, 0.0),
    ]
    ev = _ranges(ing.feed(_batch(gw, entries), S, "g").events)
    assert [(e.source_id, e.target_id) for e in ev] == [(5, 6), (8, 9)]
    assert ing.stats(S).rejected == {
        "self_range": 1,
        "bad_node": 1,
        "non_finite": 1,
        "negative": 1,
        "bad_std": 1,
    }
    assert ing.feed(_batch(gw, entries[:1], count=13), S, "g").events == ()
    assert ing.stats(S).rejected["bad_count"] == 1


def test_a_node_that_is_also_a_vehicle_at_altitude_gets_horizontal_ranges():
    d = dialect()
    uav, gw = packer(3), packer(202)
    ing = Ingest()
    hb = uav.heartbeat_encode(d.MAV_TYPE_QUADROTOR, 0, 0, 0, 4, 3).pack(uav)
    alt = uav.altitude_encode(0, 3.0, 0.0, 3.0, 3.0, 0.0, 0.0).pack(uav)
    ing.feed(hb + alt, 0, "u")
    (rep,) = _ranges(ing.feed(_batch(gw, [(3, 5000, 5.0, 0.1)]), 1, "g").events)
    assert rep.range_m == pytest.approx(4.0)
    assert [v.system_id for v in ing.stats(1).vehicles] == [3]


def test_truth_batches_are_believed_only_from_the_truth_system():
    ids = [1000, 70_000] + [0] * 13
    xs = [0.5, 1.5] + [0.0] * 13
    ing = Ingest()
    t = packer(250)
    ev = ing.feed(t.dcl_node_truth_batch_encode(0, ids, xs, xs, xs, 2).pack(t), 4, "l").events
    assert ev == (TruthSample(4, 1000, 0.5, 0.5), TruthSample(4, 70_000, 1.5, 1.5))
    liar = packer(9)
    assert (
        ing.feed(liar.dcl_node_truth_batch_encode(0, ids, xs, xs, xs, 2).pack(liar), 5, "l").events
        == ()
    )
    assert ing.stats(5).rejected == {"spoofed_truth": 1}
