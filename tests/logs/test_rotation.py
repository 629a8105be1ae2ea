"""Recording in parts under a disk budget, with real files read back."""

from __future__ import annotations

from collections import Counter
from datetime import UTC, datetime, timedelta
from itertools import count
from pathlib import Path

import pytest

from dcl_gcs.errors import ConfigError
from dcl_gcs.events import RangeReport
from logs.reader import open_session
from logs.recorder import Recorder, session_path
from logs.replay_source import Control, RawFrame, iter_session_events
from logs.rotation import RecordingPolicy, RotatingRecorder, recordings_bytes

T0 = 1_700_000_000_000_000_000
CONFIG = {"method": "dcl-sparse", "alpha": 0.5}


def clock(start: datetime = datetime(2026, 1, 1, tzinfo=UTC)):
    """A wall clock one second per call (file names)."""
    ticks = count()
    return lambda: start + timedelta(seconds=next(ticks))


def feed(rec, seconds: float, frames_per_tick: int = 20, flush: bool = False) -> int:
    """10 Hz ticks with raw frames and ranges between them; the messages sent."""
    sent = 0
    for k in range(int(seconds * 10)):
        t = T0 + k * 100_000_000
        for e in range(frames_per_tick):
            rec.raw_frame(t + e, "udp:1", bytes([e % 256]) * 40)
            rec.event(RangeReport(t + e, 1, 2, 0.5 + e * 1e-3, 0.02, "udp:1"))
            sent += 2
        if flush:
            rec.flush()
        rec.tick(t + 50_000_000, 20)
        sent += 1
    return sent


def parts_of(directory: Path) -> list[Path]:
    return sorted(directory.glob("session-*.mcap"))


def test_parts_rotate_by_session_time_and_each_starts_as_a_session(tmp_path):
    policy = RecordingPolicy(max_mb=100, max_s=1.0, budget_mb=1000)
    with RotatingRecorder(tmp_path, {"config": {"method": "dcl-sparse"}}, policy, 0, clock()) as rr:
        rr.control(T0, "start", CONFIG)
        sent = 1 + feed(rr, 3.5)
    parts = parts_of(tmp_path)
    assert len(parts) == rr.status.parts == 4
    total = 0
    for k, part in enumerate(parts):
        log = open_session(part)
        assert log.complete
        assert log.metadata["part"]["index"] == str(k + 1)
        events = list(iter_session_events(part))
        first = next(e for e in events if isinstance(e, Control | RawFrame))
        assert isinstance(first, Control) and first.action == "start" and first.config == CONFIG
        total += sum(1 for _ in open_session(part).messages())
    assert total == sent + 3  # every message in exactly one part, plus the 3 re-emitted starts
    assert rr.status.messages == total and rr.status.ok


def test_parts_rotate_by_size(tmp_path):
    policy = RecordingPolicy(max_mb=0.05, max_s=3600, budget_mb=1000)
    with RotatingRecorder(tmp_path, {}, policy, 0, clock()) as rr:
        feed(rr, 6.0, flush=True)
    parts = parts_of(tmp_path)
    assert len(parts) >= 3
    # a part ends at the first tick past the limit (plus its summary: schemas, indexes)
    assert max(p.stat().st_size for p in parts) < 1.4 * policy.max_bytes
    counts = Counter(m.topic for p in parts for m in open_session(p).messages())
    assert counts["/ticks"] == 60 and counts["/mavlink/raw"] == 1200


def old_recording(directory: Path, when: datetime, frames: int) -> Path:
    path = session_path(directory, when)
    with Recorder(path, {}, 0) as rec:
        for k in range(frames):
            rec.raw_frame(T0 + k, "udp:1", bytes(range(200)))
    return path


def test_budget_deletes_the_oldest_finished_recordings_never_the_open_one(tmp_path):
    old = [old_recording(tmp_path, datetime(2025, 1, d, tzinfo=UTC), 400) for d in (1, 2, 3)]
    keep = tmp_path / "notes.mcap"  # not a session recording: never counted or touched
    keep.write_bytes(b"x" * 100_000)
    per_file = old[0].stat().st_size
    budget_mb = (2.5 * per_file) / 1e6
    policy = RecordingPolicy(max_mb=budget_mb / 4, max_s=1.0, budget_mb=budget_mb)
    with RotatingRecorder(tmp_path, {}, policy, 0, clock()) as rr:
        feed(rr, 2.5, frames_per_tick=5, flush=True)
        st = rr.status
        assert st.active and st.ok and rr.path.exists()
    assert not old[0].exists() and st.deleted >= 1
    assert keep.exists()
    assert recordings_bytes(tmp_path) <= policy.budget_bytes + 4_000
    assert st.dir_bytes <= policy.budget_bytes + 4_000


def test_budget_stop_ends_recording_and_says_why(tmp_path):
    old_recording(tmp_path, datetime(2025, 1, 1, tzinfo=UTC), 400)
    budget_mb = recordings_bytes(tmp_path) / 1e6 + 0.01
    policy = RecordingPolicy(max_mb=0.005, max_s=3600, budget_mb=budget_mb, when_full="stop")
    rr = RotatingRecorder(tmp_path, {}, policy, 0, clock())
    feed(rr, 2.0, flush=True)
    st = rr.status
    assert not st.active and not st.ok
    assert st.error is not None and "budget" in st.error and "when_full=stop" in st.error
    assert rr.health.write_failures > 0  # what came after the stop is counted, not lost
    for p in parts_of(tmp_path):
        assert open_session(p).complete  # the stopped part was finished
    rr.close()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"max_mb": 0},
        {"max_s": -1},
        {"budget_mb": 10, "max_mb": 20},
        {"when_full": "panic"},
    ],
)
def test_bad_policies_are_refused(kwargs):
    with pytest.raises(ConfigError, match="recording policy"):
        RecordingPolicy(**kwargs)
