"""Gateway batches as columns: the same values as the per-range decode, in arrival order."""

import math

import numpy as np

from bridges.emulator import EmulatorConfig, make_swarm
from bridges.ingest import Ingest, IngestConfig
from bridges.mavlink import dialect, packer
from bridges.range_batch import BATCH_SIZE, decode_batches
from dcl_gcs.events import RangeColumns, RangeReport, horizontal_range
from tests.bridges.test_ingest_batch import _batch

S = 1_000_000_000


def test_columns_agree_with_pymavlinks_decode():
    rng = np.random.default_rng(3)
    gw = packer(200)
    d = dialect()
    entries = [
        (int(a), int(b), float(z), float(sd))
        for a, b, z, sd in zip(
            rng.integers(1, 2**32, 9),
            rng.integers(1, 2**32, 9),
            rng.uniform(0, 50, 9),
            rng.uniform(0, 1, 9),
            strict=True,
        )
    ]
    raw = _batch(gw, entries, age_us=list(range(0, 900, 100)))
    mav = d.MAVLink(None, 255, 0)
    (msg,) = mav.parse_buffer(raw)
    payload = raw[10:-2]
    assert len(payload) <= BATCH_SIZE
    cols = decode_batches([payload])
    assert cols.source.tolist() == list(msg.source_node[:9])
    assert cols.target.tolist() == list(msg.target_node[:9])
    assert cols.range_m.tolist() == list(msg.distance[:9])
    assert cols.std_m.tolist() == list(msg.distance_std[:9])
    assert cols.age_us.tolist() == list(msg.time_offset_usec[:9])
    assert cols.reason is None  # every entry usable


def test_a_gateway_datagram_is_one_columns_part_equal_to_its_reports():
    cfg = EmulatorConfig(formation="random", robots=300, side_m=10.0, radius_m=1.5, gateways=2)
    dgs = list(make_swarm(cfg).datagrams(1.0))
    ing = Ingest()
    n_cols = 0
    for dg in dgs:
        dec = ing.feed(dg.data, dg.t_ns, "udp")
        cols = [p for p in dec.parts if isinstance(p, RangeColumns)]
        n_cols += len(cols)
        assert len(cols) <= 1  # a datagram's batch frames are one run
        flat = [e for p in dec.parts for e in (p.reports() if isinstance(p, RangeColumns) else [p])]
        assert list(dec.events) == flat
    assert n_cols > 10


def test_altitudes_project_each_range_as_its_frame_came():
    uav, gw = packer(3), packer(200)
    d = dialect()
    nan = math.nan

    def alt(a: float) -> bytes:
        buf = d.MAVLink_altitude_message(0, a, nan, a, a, nan, nan).pack(uav)
        uav.seq += 1
        return buf

    # one datagram: a batch, the UAV's new altitude, a batch: the first uses the old one
    data = (
        alt(1.0) + _batch(gw, [(3, 1000, 5.0, 0.1)]) + alt(2.0) + _batch(gw, [(3, 1000, 5.0, 0.1)])
    )
    ing = Ingest(IngestConfig(altitude_std_m=0.05))
    ev = [e for e in ing.feed(data, S, "g").events if isinstance(e, RangeReport)]
    std = float(np.float32(0.1))  # as the wire carries it
    want = [horizontal_range(5.0, dh, std, 2**0.5 * 0.05) for dh in (1.0, 2.0)]
    assert [(e.range_m, e.std_m) for e in ev] == want
