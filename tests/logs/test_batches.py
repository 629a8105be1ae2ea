"""Range reports batched per datagram, older one-report files, and the lean writer's file
read by the plain mcap library."""

from __future__ import annotations

import base64
import json
import math

import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from dcl_gcs.events import RangeReport, VehicleSeen
from logs import schemas as s
from logs.info import summarize
from logs.reader import open_session
from logs.recorder import Recorder
from logs.replay_source import RawFrame, iter_session_events


def _datagram_session(path, rng: np.random.Generator, datagrams: int = 50):
    """raw_frame then its reports, as Session.on_data does; returns what went in."""
    sent: list[object] = []
    with Recorder(path, {}, flush_interval_s=0) as rec:
        for k in range(datagrams):
            t = 1_000_000 * (k + 1)
            data = rng.bytes(int(rng.integers(20, 400)))
            rec.raw_frame(t, "udp:1", data)
            sent.append(RawFrame(t, "udp:1", data))
            if k % 10 == 0:
                v = VehicleSeen(t, 1 + k % 5, k == 0, "udp:1")
                rec.event(v)
                sent.append(v)
            for _ in range(int(rng.integers(0, 9))):
                r = RangeReport(
                    t, 1 + k % 5, int(rng.integers(1, 30)), float(rng.uniform()), 0.01, "udp:1"
                )
                rec.event(r)
                sent.append(r)
    return sent


def test_a_datagrams_reports_are_one_message_and_come_back_exactly(tmp_path):
    rng = np.random.default_rng(3)
    path = tmp_path / "d.mcap"
    sent = _datagram_session(path, rng)
    back = list(iter_session_events(path, include_events=True))
    assert back == sent  # order, values and float bits (dataclass equality on floats)
    n_batches = sum(1 for m in open_session(path).messages([s.RANGES]))
    datagrams_with_ranges = len({e.t_ns for e in sent if isinstance(e, RangeReport)})
    assert n_batches == datagrams_with_ranges


def test_odd_values_survive_a_batch(tmp_path):
    path = tmp_path / "odd.mcap"
    odd = [
        RangeReport(5, 1, 2, math.nan, 0.0, "l"),
        RangeReport(5, 1, 3, math.inf, 1e-310, "l"),
        RangeReport(5, 3, 1, -0.0, 0.25, "l"),
        RangeReport(5, 4, 1, np.float64(0.1), np.float64(0.2), "l"),  # numpy scalars
        RangeReport(6, 4, 1, 0.5, 0.1, "other link"),
    ]
    with Recorder(path, {}, flush_interval_s=0) as rec:
        for r in odd:
            rec.event(r)
    events = list(iter_session_events(path, include_events=True))
    back = [e for e in events if isinstance(e, RangeReport)]
    assert len(back) == len(events) == 5
    assert math.isnan(back[0].range_m) and back[1].range_m == math.inf
    assert math.copysign(1.0, back[2].range_m) == -1.0 and back[1].std_m == 1e-310
    assert (back[3].range_m, back[3].std_m, back[4].link) == (0.1, 0.2, "other link")
    assert [m.payload["count"] for m in open_session(path).messages([s.RANGES])] == [4, 1]


def test_plain_reader_reads_the_batch_payload_as_documented(tmp_path):
    path = tmp_path / "d.mcap"
    sent = _datagram_session(path, np.random.default_rng(5), datagrams=20)
    reports = [e for e in sent if isinstance(e, RangeReport)]
    got = []
    with open(path, "rb") as f:
        for schema, channel, msg in make_reader(f).iter_messages(topics=[s.RANGES]):
            assert schema is not None
            assert schema.name == "dcl_gcs.RangeReport" and channel.message_encoding == "json"
            p = json.loads(msg.data)
            assert msg.log_time == p["t_ns"]
            for a, b, r, sd in s.RANGE_RECORD.iter_unpack(base64.b64decode(p["reports_b64"])):
                got.append(RangeReport(p["t_ns"], a, b, r, sd, p["link"]))
    assert got == reports


def test_files_with_one_report_per_message_still_read(tmp_path):
    """A file as the mcap library wrote them before batching (the golden file is one too)."""
    path = tmp_path / "old.mcap"
    old = [RangeReport(10 + k, 1, 2 + k, 0.1 * k, 0.01, "udp:1") for k in range(5)]
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start()
        name, _schema = s.SCHEMAS[s.RANGES]
        cid = w.register_channel(s.RANGES, "json", w.register_schema(name, "jsonschema", b"{}"))
        for r in old:
            p = {
                "t_ns": r.t_ns,
                "source_id": r.source_id,
                "target_id": r.target_id,
                "range_m": r.range_m,
                "std_m": r.std_m,
                "link": r.link,
            }
            w.add_message(cid, r.t_ns, json.dumps(p).encode(), r.t_ns)
        w.finish()
    assert list(iter_session_events(path, include_events=True)) == old
    assert summarize(path).robots == (1, 2, 3, 4, 5, 6)


def _ranges_payloads(path) -> list[bytes]:
    with open(path, "rb") as f:
        return [m.data for _, ch, m in make_reader(f).iter_messages() if ch.topic == s.RANGES]


def test_columns_are_recorded_as_their_reports_would_be(tmp_path):
    from dcl_gcs.events import RangeColumns

    rng = np.random.default_rng(11)
    items: list[RangeReport | RangeColumns] = []
    for k in range(40):  # per-vehicle reports and gateway columns, some sharing a datagram
        t = 1_000 * (k // 2)
        n = int(rng.integers(1, 30))
        cols = RangeColumns(
            np.full(n, t, dtype=np.int64),
            rng.integers(1, 2**31 - 1, n),
            rng.integers(1, 2**31 - 1, n),
            rng.uniform(0, 100, n),
            rng.uniform(0, 1, n),
            "udp:1" if k % 3 else "udp:2",
        )
        items.append(cols if k % 2 else cols.reports()[0])
    as_reports = [
        r for it in items for r in (it.reports() if isinstance(it, RangeColumns) else [it])
    ]
    for name, evs in (("cols", items), ("reports", as_reports)):
        with Recorder(tmp_path / f"{name}.mcap", {}, flush_interval_s=0) as rec:
            for ev in evs:
                rec.event(ev)
    assert _ranges_payloads(tmp_path / "cols.mcap") == _ranges_payloads(tmp_path / "reports.mcap")
    back = [e for e in iter_session_events(tmp_path / "cols.mcap", include_events=True)]
    assert back == as_reports


def test_gateway_node_ids_beyond_int32_are_recorded_and_read_back():
    """Node ids are 32-bit unsigned (DCL_RANGE_BATCH): ids from 2**31 up were lost from
    /ranges with an encode error while the records held int32."""
    ids = np.array([7, 2**31, 2**32 - 1], dtype=np.int64)
    z, sd = np.array([1.5, 2.5, 3.5]), np.array([0.1, 0.1, 0.2])
    cols = s.encode_range_columns(5, "udpin:a", ids, ids[::-1].copy(), z, sd)
    reports = [
        RangeReport(5, int(a), int(b), float(r), float(e), "udpin:a")
        for a, b, r, e in zip(ids, ids[::-1], z, sd, strict=True)
    ]
    assert cols == s.encode_range_batch(5, "udpin:a", reports)  # one format, either way in
    assert s.decode_ranges(json.loads(cols)) == reports
