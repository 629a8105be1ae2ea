"""ServiceBackend: what the API sees of a session holding emulator data, through a fake
ServiceParts (recording, links and ticker faked; the session is real)."""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import pytest

from api.hub import Hub
from api.models import TickMessage as TickMessageModel
from api.shaping import tick_message
from api.views import ConfigUpdate, RecordingStatus
from dcl_gcs.app.backend import ServiceBackend, ServiceParts, up_by_id
from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.session import Session
from dcl_gcs.engine import EngineConfig
from dcl_gcs.errors import ConfigError


@dataclass
class FakeRecording:
    now: RecordingStatus = field(default_factory=lambda: RecordingStatus(active=False))

    def status(self) -> RecordingStatus:
        return self.now

    def start(self) -> RecordingStatus:
        self.now = RecordingStatus(True, "/rec/a.mcap", messages=3, bytes=100, parts=1)
        return self.now

    def stop(self) -> RecordingStatus:
        self.now = replace(self.now, active=False)
        return self.now


@dataclass
class FakeLinks:
    urls: tuple[str, ...] = ("udpin:127.0.0.1:14550",)
    open_count: int = 0
    dropped: int = 0


@dataclass
class FakeTicker:
    late_ticks: int = 0
    overrun_ticks: int = 0
    skipped_ticks: int = 0
    durations: list[float] = field(default_factory=list)

    def durations_s(self) -> list[float]:
        return list(self.durations)


@dataclass
class FakeParts:
    session: Session
    config: ServiceConfig
    recording: FakeRecording = field(default_factory=FakeRecording)
    links: FakeLinks = field(default_factory=FakeLinks)
    ticker: FakeTicker = field(default_factory=FakeTicker)
    hub: Hub = field(default_factory=Hub)
    started_ns: int = 0
    submitted: list[tuple[str, EngineConfig | None, int | None]] = field(default_factory=list)

    def submit(
        self, action: str, config: EngineConfig | None, iterations_per_tick: int | None
    ) -> None:
        self.submitted.append((action, config, iterations_per_tick))


@pytest.fixture
def parts(fed_service: Any) -> FakeParts:
    p = FakeParts(fed_service.session, fed_service.config)
    assert isinstance(p, ServiceParts)
    return p


def test_views(parts: FakeParts) -> None:
    b = ServiceBackend(parts)
    robots = b.robots()
    assert [r.id for r in robots] == list(range(1, 10))
    assert all(r.up and r.link is not None and r.link.packets > 0 for r in robots)
    assert sum(r.kind == "UAV" for r in robots) == 1
    h = b.health()
    unsure = [r.id for r in robots if r.status != "localized"]
    assert all(r.status is not None for r in robots)  # the engine judged every robot
    assert h.ticks == parts.session.counters.ticks
    assert (h.status == "degraded") == bool(unsure) and len(h.problems) == bool(unsure)
    assert b.ready().reason == "links not open"
    parts.links.open_count = 1
    assert b.ready().ready
    m = b.metrics()
    assert m.robots == 9 and m.counters.reads == parts.session.counters.frames
    assert m.websocket.published == 0
    g = b.graph()
    assert all(e.a < e.b and e.age_s >= 0 for e in g.edges)
    # dcl-mds solves with the robust loss: each measured edge has its weight; clean ranges
    # give no outliers
    weights = [e.weight for e in g.edges if e.weight is not None]
    assert weights and all(0 < w <= 1 for w in weights)
    assert not any(e.outlier for e in g.edges)
    est = b.estimates()
    assert est.tick == m.ticks and est.aligned_to_truth is not None
    assert len(est.aligned_to_truth) == 9 and est.ale == m.ale
    assert b.session().engine.method == "dcl-mds"


def test_tick_message_is_the_documented_model(parts: FakeParts) -> None:
    sess = parts.session
    est, score = sess.latest, sess.latest_score
    assert est is not None
    msg = tick_message(est, score, up_by_id(sess.view.vehicles), sess.engine.edges(est.t_ns))
    wire = json.loads(msg.to_json())
    assert wire == json.loads(json.dumps(asdict(msg)))  # the hand-built JSON is the dataclass
    TickMessageModel.model_validate(wire)
    assert wire["type"] == "tick" and len(wire["robots"]) == 9 and wire["edges"]
    assert len(wire["aligned"]) == len(wire["truth"]) == 9


def test_tick_timing_and_overruns_degrade_health(parts: FakeParts) -> None:
    parts.ticker.durations = [0.01] * 50 + [0.3] * 5
    parts.ticker.late_ticks, parts.ticker.overrun_ticks, parts.ticker.skipped_ticks = 4, 5, 2
    h = ServiceBackend(parts).health()
    assert h.ticking.p50_s == 0.01 and h.ticking.max_s == 0.3 and h.ticking.budget_s == 0.1
    assert h.status == "degraded" and "ticks overrun" in h.problems[0]
    assert "5 cut short, 2 skipped" in h.problems[0]


def test_recording_problems_degrade_health(parts: FakeParts) -> None:
    parts.recording.now = RecordingStatus(False, "/rec/a.mcap", ok=False, error="disk full")
    parts.recording.now = replace(parts.recording.now, dir_bytes=10, budget_bytes=10)
    h = ServiceBackend(parts).health()
    robots = [p for p in h.problems if "not localized" in p]  # e.g. `uncertain` ones
    assert h.status == "degraded" and len(h.problems) == 2 + len(robots)
    assert "disk full" in h.problems[0] and "disk budget" in h.problems[1]


def test_configure_validates_then_submits(parts: FakeParts) -> None:
    b = ServiceBackend(parts)
    b.configure(ConfigUpdate(alpha=0.3, iterations_per_tick=7, method="central"))
    action, cfg, ipt = parts.submitted[-1]
    assert action == "reconfigure" and ipt == 7
    assert cfg is not None and (cfg.method, cfg.solver.alpha) == ("central", 0.3)
    for bad in (
        ConfigUpdate(iterations_per_tick=0),
        ConfigUpdate(radius_m=-1.0),
        ConfigUpdate(method="nope"),
    ):
        with pytest.raises(ConfigError):
            b.configure(bad)
    assert len(parts.submitted) == 1
    b.reset()
    assert parts.submitted[-1] == ("reset", None, None)


def test_degraded_after_a_divergence(parts: FakeParts) -> None:
    parts.session.engine.divergences = 1
    parts.session.view = parts.session.snapshot(0)  # as after the next tick
    h = ServiceBackend(parts).health()
    assert h.status == "degraded" and "divergence" in h.problems[0]


def test_recording_views(parts: FakeParts) -> None:
    b = ServiceBackend(parts)
    started = b.start_recording()
    assert started.active and b.session().recording.active
    stopped = b.stop_recording()
    assert stopped.path == started.path and not stopped.active


def test_the_real_service_parts(fed_service: Any) -> None:
    assert isinstance(fed_service, ServiceParts)
    b = ServiceBackend(fed_service)
    assert b.stop_recording().active is False
    started = b.start_recording()
    assert started.active and started.path is not None
    b.configure(ConfigUpdate(iterations_per_tick=3))
    assert fed_service.session.iterations_per_tick == 3
    stopped = b.stop_recording()
    assert stopped.path == started.path and stopped.ok and not stopped.active


def test_links_show_what_each_link_refused(parts: FakeParts) -> None:
    """A frame with a broken CRC and a NaN range on a second link are counted on that link,
    not on the swarm's."""
    from bridges.mavlink import packer

    sess = parts.session
    mav = packer(7, 1, None, 0, 1000)
    frame = bytearray(mav.dcl_range_encode(0, 1.0, 0.01, 3, 1).pack(mav))
    frame[-1] ^= 0xFF
    nan = mav.dcl_range_encode(0, float("nan"), 0.01, 3, 1).pack(mav)
    now = time.time_ns()
    sess.on_data(bytes(frame) + nan, now, "udpin:127.0.0.1:14999")
    sess.view = sess.snapshot(now + 10**10)  # past the reports' refresh interval
    links = {k.name: k for k in ServiceBackend(parts).links()}
    swarm, other = links["udpin:127.0.0.1:14550"], links["udpin:127.0.0.1:14999"]
    assert swarm.vehicles == 9 and swarm.packets > 0 and swarm.crc_errors == 0
    assert other.reads == 1 and other.packets == 1 and other.vehicles == 1
    assert other.crc_errors == 1 and other.rejected == {"non_finite": 1}
