from __future__ import annotations

import json
import shutil
from dataclasses import replace
from datetime import UTC, datetime, timedelta, timezone
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from dcl_gcs.events import RangeReport
from logs.info import summarize
from logs.reader import open_session
from logs.recorder import Recorder, session_path
from logs.replay_source import RecordedEstimate, iter_session_events, read_estimates
from tests.logs.conftest import make_estimate


def test_plain_mcap_reader_sees_channels_schemas_and_counts(small_session):
    path, counts = small_session
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        schema_of = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        encodings = {
            (c.message_encoding, summary.schemas[c.schema_id].encoding)
            for c in summary.channels.values()
        }
        per_topic: dict[str, int] = {}
        for _schema, channel, _msg in reader.iter_messages():
            per_topic[channel.topic] = per_topic.get(channel.topic, 0) + 1
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        chunks = summary.chunk_indexes
    assert schema_of["/scene"] == "foxglove.SceneUpdate"
    assert schema_of["/tf"] == "foxglove.FrameTransform"
    assert schema_of["/estimates"] == "dcl_gcs.Estimate"
    assert schema_of["/mavlink/raw"] == "dcl_gcs.RawFrame"
    assert set(schema_of) == set(counts)
    assert encodings == {("json", "jsonschema")}
    assert per_topic == {t: n for t, n in counts.items() if n}
    assert meta["config"]["method"] == "dcl-sparse"
    assert meta["software"]["name"] == "dcl-gcs" and meta["software"]["version"]
    assert chunks and all(c.compression == "zstd" for c in chunks)


def test_recorded_order_and_seq(small_session):
    path, counts = small_session
    msgs = list(open_session(path).messages())
    assert [m.seq for m in msgs] == list(range(len(msgs)))
    assert len(msgs) == sum(counts.values())
    assert msgs[0].topic == "/control"
    # raw frame k is followed by its range report
    raw_idx = [i for i, m in enumerate(msgs) if m.topic == "/mavlink/raw"]
    assert all(msgs[i + 1].topic == "/ranges" for i in raw_idx)


def test_estimates_and_raw_bytes_round_trip_bit_for_bit(tmp_path):
    rng = np.random.default_rng(7)
    path = tmp_path / "e.mcap"
    ests = [make_estimate(rng, 10 * k, k, n=9) for k in range(1, 20)]
    ests[3].position_m[0, 0] = -0.0
    ests[4].position_m[1, 1] = 1e-310  # subnormal
    frames = [rng.bytes(40) for _ in range(10)]
    with Recorder(path, {}) as rec:
        for k, fr in enumerate(frames):
            rec.raw_frame(k, "tcp:5760", fr)
        for e in ests:
            rec.estimate(e)
    back = read_estimates(path)
    assert len(back) == len(ests)
    for got, want in zip(back, ests, strict=True):
        assert isinstance(got, RecordedEstimate)
        assert got.differences(want) == []
        assert got.position_m.tobytes() == want.position_m.tobytes()
    moved = make_estimate(np.random.default_rng(7), 10, 1, n=9)
    moved.position_m[2, 1] = np.nextafter(moved.position_m[2, 1], np.inf)
    assert back[0].differences(moved) == ["position_m"]
    raws = [ev.data for ev in iter_session_events(path) if hasattr(ev, "data")]
    assert raws == frames


def test_session_path_is_utc(tmp_path):
    now = datetime(2025, 3, 4, 5, 6, 7, 890000, tzinfo=timezone(timedelta(hours=2)))
    p = session_path(tmp_path, now)
    assert p == tmp_path / "session-20250304T030607.890000Z.mcap"
    assert session_path(tmp_path, datetime(2025, 1, 1, tzinfo=UTC)).name.startswith(
        "session-20250101T000000"
    )


def test_full_disk_is_reported_not_raised():
    rec = Recorder(Path("/dev/full"), {"config": {"a": "b"}}, flush_interval_s=0)
    for k in range(50):
        rec.event(RangeReport(k, 1, 2, 0.5))
    rec.flush()
    rec.event(RangeReport(99, 1, 2, 0.5))
    rec.close()
    rec.close()  # idempotent
    h = rec.health
    assert not h.ok and h.error is not None and "No space left" in h.error
    assert h.write_failures >= 2


def test_unwritable_directory_is_reported_not_raised(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    rec = Recorder(blocker / "sub" / "s.mcap", {})  # parent is a file
    rec.tick(1, 20)
    rec.close()
    h = rec.health
    assert not h.ok and h.error and h.write_failures == 2 and h.messages == 0


def test_removed_file_is_reported(tmp_path):
    d = tmp_path / "sessions"
    rec = Recorder(d / "s.mcap", {}, flush_interval_s=0)
    rec.tick(1, 20)
    rec.flush()
    assert rec.health.ok
    shutil.rmtree(d)
    rec.tick(2, 20)
    rec.flush()
    rec.tick(3, 20)
    h = rec.health
    assert not h.ok and "removed" in (h.error or "")
    assert h.write_failures >= 2
    rec.close()


def test_periodic_flush_makes_an_open_file_readable(tmp_path):
    path = tmp_path / "live.mcap"
    rec = Recorder(path, {"config": {"x": "1"}}, flush_interval_s=0.05)
    opened = rec.health.bytes_written  # header, metadata, schemas, channels
    for k in range(100):
        rec.tick(k, 20)
    deadline = 50
    while deadline and rec.health.bytes_written <= opened:
        import time

        time.sleep(0.02)
        deadline -= 1
    copy = tmp_path / "copy.mcap"
    shutil.copy(path, copy)  # what a SIGKILL would leave
    log = open_session(copy)
    got = list(log.messages())
    assert len(got) == 100 and log.truncated and not log.complete
    assert log.metadata["config"] == {"x": "1"}
    rec.close()
    assert rec.health.ok and rec.health.messages == 100


@pytest.mark.parametrize("bad", [object(), "range"])
def test_unknown_event_type_is_a_programming_error(tmp_path, bad):
    with Recorder(tmp_path / "s.mcap", {}) as rec, pytest.raises(TypeError):
        rec.event(bad)


def test_metadata_values_are_json_not_python_repr(tmp_path):
    path = tmp_path / "meta.mcap"
    meta: dict[str, dict[str, object]] = {
        "replay": {"source": "a.mcap", "overrides": {"alpha": 0.5, "methods": ["dcl-mds"]}},
        "engine": {"method": "dcl-sparse", "seed": None, "fixed": True, "radius_m": 0.4},
        "numpy": {"n": np.int64(3), "xy": np.array([0.5, 1.0])},
    }
    with Recorder(path, meta):
        pass
    got = open_session(path).metadata
    assert json.loads(got["replay"]["overrides"]) == {"alpha": 0.5, "methods": ["dcl-mds"]}
    assert got["replay"]["source"] == "a.mcap"
    assert got["engine"] == {
        "method": "dcl-sparse",
        "seed": "null",
        "fixed": "true",
        "radius_m": "0.4",
    }
    assert got["numpy"] == {"n": "3", "xy": "[0.5, 1.0]"}
    assert summarize(path).methods == ("dcl-sparse",)


def test_a_big_swarms_estimates_are_arrays_and_round_trip_bit_for_bit(tmp_path):
    """From ESTIMATE_ARRAYS_FROM robots /estimates holds base64 arrays (a 10,000-robot list
    in JSON cost 20 ms a tick); they read back to the same bits, ids above 2**31 too, and
    `logs info` counts their robots."""
    from logs import schemas as s

    rng = np.random.default_rng(11)
    n = s.ESTIMATE_ARRAYS_FROM
    path = tmp_path / "big.mcap"
    ests = [make_estimate(rng, 10**8 * k, k, n=n) for k in range(1, 4)]
    ests[0] = replace(ests[0], robot_ids=tuple(range(2**32 - n, 2**32)))
    ests[1].position_m[5, 0] = -0.0
    with Recorder(path, {}) as rec:
        for e in ests:
            rec.estimate(e)
    payloads = [m.payload for m in open_session(path).messages() if m.topic == s.ESTIMATES]
    assert all("robot_ids_b64" in p and "position_m" not in p for p in payloads)
    back = read_estimates(path)
    for got, want in zip(back, ests, strict=True):
        assert got.differences(want) == []
        assert got.position_m.tobytes() == want.position_m.tobytes()
    assert len(summarize(path).robots) >= n
    small = make_estimate(rng, 0, 0, n=n - 1)
    assert "position_m" in s.estimate_payload(small)  # below: JSON lists, as before


def test_the_scene_is_drawn_at_a_bounded_rate_of_robots_per_second(tmp_path):
    """Every estimate of a small swarm, one every SCENE interval of a big one; /tf with it."""
    from logs import schemas as s
    from logs.recorder import scene_interval_ns

    rng = np.random.default_rng(2)
    for n, expect in ((25, 20), (2000, 1 + (19 * 10**8) // scene_interval_ns(2000))):
        path = tmp_path / f"scene{n}.mcap"
        with Recorder(path, {}) as rec:
            for k in range(20):
                rec.estimate(make_estimate(rng, 10**8 * k, k, n=n))
        topics = [m.topic for m in open_session(path).messages()]
        assert topics.count(s.ESTIMATES) == 20
        assert topics.count(s.SCENE) == topics.count(s.TRANSFORMS) == expect
