"""The API's view of the running service (implements `api.backend.Backend`).

It reads the service through `ServiceParts`, a small Protocol the composition root
implements, and returns the frozen views of `api.views`, shaped by `api.shaping` (and the
bridge's vehicle reports here: the API does not know the bridge's types).
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import asdict
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from api.shaping import (
    TickerPart,
    engine_settings,
    estimate_view,
    graph_view,
    problems,
    tick_timing,
)
from api.views import (
    AlePoint,
    ConfigUpdate,
    EstimateView,
    GraphView,
    Health,
    LinkShare,
    LinkView,
    MetricsView,
    Ready,
    RecordingStatus,
    ReplayCommand,
    ReplayStatus,
    RobotView,
    SessionInfoView,
    TickTiming,
    Traffic,
    VehicleLink,
    WebSocketFigures,
)
from dcl_gcs import __version__
from dcl_gcs.engine import check_iterations
from dcl_gcs.errors import ConfigError

if TYPE_CHECKING:
    from api.hub import Hub
    from bridges.stats import IngestReport, VehicleReport
    from dcl_gcs.app.config import ServiceConfig
    from dcl_gcs.app.session import Session, SessionView
    from dcl_gcs.engine import EngineConfig


# -- what the backend needs from the service ---------------------------------------------------
class RecordingPart(Protocol):
    def status(self) -> RecordingStatus: ...
    def start(self) -> RecordingStatus: ...
    def stop(self) -> RecordingStatus: ...


class LinksPart(Protocol):
    @property
    def urls(self) -> tuple[str, ...]: ...
    @property
    def open_count(self) -> int: ...
    @property
    def dropped(self) -> int: ...


class ReplayPart(Protocol):
    """A served replay's controls (`dcl_gcs.app.replay_serve.ReplayControl`)."""

    def status(self) -> ReplayStatus: ...
    def command(self, command: ReplayCommand) -> ReplayStatus: ...


@runtime_checkable
class ServiceParts(Protocol):
    """The service's pieces the API reads. The session is read only through its `view`
    (the snapshot of its last tick: the engine runs on another thread). `submit` runs a
    control action ("reconfigure" with a validated config and/or iterations per tick, or
    "reset") on the engine's thread and returns once it ran; it raises a ConfigError for a
    value the engine refuses."""

    @property
    def session(self) -> Session: ...
    @property
    def recording(self) -> RecordingPart: ...
    @property
    def links(self) -> LinksPart: ...
    @property
    def ticker(self) -> TickerPart: ...
    @property
    def hub(self) -> Hub: ...
    @property
    def config(self) -> ServiceConfig: ...
    @property
    def started_ns(self) -> int: ...
    def submit(
        self, action: str, config: EngineConfig | None, iterations_per_tick: int | None
    ) -> None: ...


# -- the bridge's reports, shaped -------------------------------------------------------------
def up_by_id(vehicles: Iterable[VehicleReport]) -> dict[int, bool]:
    """Link state by system id, from the ingest's vehicle reports."""
    return {v.system_id: v.up for v in vehicles}


def _vehicle_link(v: VehicleReport) -> VehicleLink:
    return VehicleLink(
        mav_type=v.mav_type,
        packets=v.packets,
        lost=v.lost,
        loss_pct=v.loss_pct,
        out_of_order=v.out_of_order,
        rate_hz=v.rate_hz,
        ranges=v.ranges,
        altitude_m=v.altitude_m,
        crc_errors=v.crc_errors,
        unknown_messages=v.unknown_messages,
        signing_accepted=v.signing_accepted,
        signing_rejected=v.signing_rejected,
        rejected=dict(v.rejected),
        links={n: LinkShare(s.packets, s.lost, s.loss_pct) for n, s in v.links.items()},
    )


def link_views(report: IngestReport | None) -> list[LinkView]:
    """Each link's figures, with the vehicles heard on it (by the vehicles' per-link shares)."""
    if report is None:
        return []
    heard: dict[str, list[bool]] = {}
    for v in report.vehicles:
        for name in v.links:
            heard.setdefault(name, []).append(v.up)
    out = []
    for k in report.links:
        ups = heard.get(k.name, [])
        out.append(
            LinkView(
                name=k.name,
                up=k.up,
                vehicles=len(ups),
                vehicles_up=sum(ups),
                reads=k.reads,
                bytes=k.bytes,
                packets=k.packets,
                lost=k.lost,
                loss_pct=k.loss_pct,
                rate_hz=k.rate_hz,
                last_seen_s=k.last_seen_s,
                noise_bytes=k.noise_bytes,
                crc_errors=k.crc_errors,
                unknown_messages=k.unknown_messages,
                signing_accepted=k.signing_accepted,
                signing_rejected=k.signing_rejected,
                rejected=dict(k.rejected),
                dropped_frames=k.dropped_frames,
                dropped_bytes=k.dropped_bytes,
            )
        )
    return out


# -- the backend --------------------------------------------------------------------------------
class ServiceBackend:
    """replay: the controls of a served replay (None for a live service)."""

    def __init__(self, parts: ServiceParts, replay: ReplayPart | None = None) -> None:
        self.parts = parts
        self._replay = replay

    @property
    def _view(self) -> SessionView:
        return self.parts.session.view

    def _timing(self) -> TickTiming:
        return tick_timing(self.parts.ticker, self.parts.config.tick_hz)

    def health(self) -> Health:
        view = self._view
        rec = self.parts.recording.status()
        timing = self._timing()
        found = problems(rec, timing, view.divergences, self._robots(view))
        return Health(
            status="degraded" if found else "ok",
            uptime_s=(time.time_ns() - self.parts.started_ns) / 1e9,
            ticks=view.counters.ticks,
            recording=rec,
            ticking=timing,
            problems=found,
        )

    def ready(self) -> Ready:
        n = self.parts.links.open_count
        if not n:
            return Ready(False, "links not open")
        if self._view.counters.ticks == 0:
            return Ready(False, "engine has not ticked yet")
        return Ready(True, f"{n} link(s) open, ticking")

    def robots(self) -> list[RobotView]:
        return self._robots(self._view)

    @staticmethod
    def _robots(view: SessionView) -> list[RobotView]:
        seen = {v.system_id: v for v in view.vehicles}
        uav = set(view.uav_ids)
        judged = {r.id: r for r in estimate_view(view.estimate, None, {}).robots}
        out = []
        for rid in sorted(set(view.robot_ids) | set(seen)):
            v = seen.get(rid)
            j = judged.get(rid)
            out.append(
                RobotView(
                    id=rid,
                    kind="UAV" if rid in uav or (v is not None and v.is_uav) else "UGV",
                    up=v is not None and v.up,
                    last_seen_s=None if v is None else v.last_seen_s,
                    link=None if v is None else _vehicle_link(v),
                    status=None if j is None else j.status,
                    std_m=None if j is None else j.std_m,
                )
            )
        return out

    def links(self) -> list[LinkView]:
        return link_views(self._view.ingest)

    def graph(self) -> GraphView:
        view = self._view
        now = time.time_ns()
        return graph_view(view.edges, view.edge_weights, view.config.radius_m, view.t_ns, now)

    def estimates(self) -> EstimateView:
        view = self._view
        return estimate_view(view.estimate, view.score, up_by_id(view.vehicles))

    def metrics(self) -> MetricsView:
        view = self._view
        c = view.counters
        ingest = view.ingest
        rejected = {} if ingest is None else dict(ingest.rejected)
        if self.parts.links.dropped:
            rejected["inbox_full"] = self.parts.links.dropped
        for k, v in c.rejected.items():
            rejected[f"engine_{k}"] = int(v)
        hub = self.parts.hub
        score = view.score
        return MetricsView(
            ticks=c.ticks,
            iterations=view.iterations,
            residual_m=float(view.residual_m),
            ale=None if score is None else score.ale,
            rmse_m=None if score is None else score.rmse_m,
            robots=len(view.robot_ids),
            edges=len(view.edge_table),
            divergences=view.divergences,
            counters=Traffic(
                reads=c.frames,
                bytes=c.bytes,
                ranges=c.ranges,
                vehicle_heartbeats=c.vehicles_seen,
                truth_samples=c.truth_samples,
                packets=0 if ingest is None else ingest.packets,
                lost=0 if ingest is None else ingest.lost,
            ),
            rejected=rejected,
            websocket=WebSocketFigures(
                clients=len(hub.subscribers),
                published=hub.published,
                dropped=sum(s.dropped for s in hub.subscribers),
            ),
            ticking=self._timing(),
            recording=self.parts.recording.status(),
        )

    def ale_history(self) -> list[AlePoint]:
        return [AlePoint(t, a) for t, a in self._view.ale_history]

    def session(self) -> SessionInfoView:
        view = self._view
        return SessionInfoView(
            engine=engine_settings(view.config),
            iterations_per_tick=view.iterations_per_tick,
            tick_hz=self.parts.config.tick_hz,
            links=self.parts.links.urls,
            recording=self.parts.recording.status(),
            version=__version__,
        )

    def configure(self, change: ConfigUpdate) -> SessionInfoView:
        """Validate here (a ConfigError is the client's 400), then run it on the engine."""
        changes = {k: v for k, v in asdict(change).items() if v is not None}
        new = self._view.config.changed(changes)
        ipt = change.iterations_per_tick
        if ipt is not None:
            check_iterations(ipt)
        self.parts.submit("reconfigure", new, ipt)
        return self.session()

    def reset(self) -> SessionInfoView:
        self.parts.submit("reset", None, None)
        return self.session()

    def start_recording(self) -> RecordingStatus:
        return self.parts.recording.start()

    def stop_recording(self) -> RecordingStatus:
        return self.parts.recording.stop()

    def replay(self) -> ReplayStatus | None:
        return None if self._replay is None else self._replay.status()

    def replay_command(self, command: ReplayCommand) -> ReplayStatus:
        if self._replay is None:
            raise ConfigError("not a replay: nothing to play, pause or seek")
        return self._replay.command(command)
