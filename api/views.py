"""What the API shows, as plain frozen values: the `Backend` returns these, the routes
serialise them through the pydantic mirrors in `api.models`, and the WebSocket sends
`TickMessage`.

One estimate view (`EstimateView`) serves REST (`GET /api/v1/estimates`), the WebSocket tick
message (`TickMessage.of`) and whatever else publishes a tick (the recorder's estimate, the
downlink): shape an estimate once, here.

Fields that another part of the service fills in later are optional and None today:
per-robot `status` and `std_m`, per-edge `weight` and `outlier`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

Kind = Literal["UGV", "UAV"]
HealthStatus = Literal["ok", "degraded"]
# What the engine says of each robot (DESIGN.md); None until the engine reports it.
RobotStatus = Literal["localized", "ambiguous", "unlocalizable", "split", "uncertain"]


@dataclass(frozen=True)
class RecordingStatus:
    """The recording: active or not, its current file (or the last one after a stop).

    bytes: of the current file; parts: files of this recording (rotation by size or time);
    dir_bytes: everything in the recording directory; budget_bytes: the directory's disk
    budget (None: no budget). ok False with `error` when the recording failed or was stopped
    (for instance on the disk budget).
    """

    active: bool
    path: str | None = None
    ok: bool = True
    error: str | None = None
    messages: int = 0
    bytes: int = 0
    parts: int = 0
    dir_bytes: int = 0
    budget_bytes: int | None = None


@dataclass(frozen=True)
class TickTiming:
    """How the tick loop keeps its rate.

    late_ticks: ticks started after their deadline; overrun_ticks: ticks cut short by their
    time budget; skipped_ticks: ticks not run at all; durations over the last ticks (None
    before the first): median, 99th percentile and maximum, in seconds; budget_s: 1/tick_hz.
    """

    late_ticks: int = 0
    overrun_ticks: int = 0
    skipped_ticks: int = 0
    budget_s: float = 0.0
    last_s: float | None = None
    p50_s: float | None = None
    p99_s: float | None = None
    max_s: float | None = None


@dataclass(frozen=True)
class Health:
    status: HealthStatus
    uptime_s: float
    ticks: int
    recording: RecordingStatus
    ticking: TickTiming
    problems: tuple[str, ...] = ()


@dataclass(frozen=True)
class Ready:
    ready: bool
    reason: str


@dataclass(frozen=True)
class LinkShare:
    """One vehicle's traffic on one link."""

    packets: int
    lost: int
    loss_pct: float


@dataclass(frozen=True)
class VehicleLink:
    """What the ground station heard of one vehicle (MAVLink sequence numbers give loss)."""

    mav_type: int | None = None
    packets: int = 0
    lost: int = 0
    loss_pct: float = 0.0
    out_of_order: int = 0
    rate_hz: float = 0.0
    ranges: int = 0
    altitude_m: float | None = None
    crc_errors: int = 0
    unknown_messages: int = 0
    signing_accepted: int = 0
    signing_rejected: int = 0
    rejected: Mapping[str, int] = field(default_factory=dict)
    links: Mapping[str, LinkShare] = field(default_factory=dict)


@dataclass(frozen=True)
class LinkView:
    """One link of the ground station (a socket, a TCP server, a serial port): what it read,
    what was valid, what was thrown away and why. vehicles / vehicles_up: the vehicles heard
    on it; reads: datagrams or stream chunks; dropped_*: frames it could not send."""

    name: str
    up: bool
    vehicles: int
    vehicles_up: int
    reads: int
    bytes: int
    packets: int
    lost: int
    loss_pct: float
    rate_hz: float
    last_seen_s: float | None
    noise_bytes: int
    crc_errors: int
    unknown_messages: int
    signing_accepted: int
    signing_rejected: int
    rejected: Mapping[str, int]
    dropped_frames: int
    dropped_bytes: int


@dataclass(frozen=True)
class RobotView:
    """A robot of the engine or a vehicle heard on a link (link None: never heard itself,
    only ranged to by others)."""

    id: int
    kind: Kind
    up: bool
    last_seen_s: float | None
    link: VehicleLink | None = None
    status: RobotStatus | None = None
    std_m: float | None = None


@dataclass(frozen=True)
class EdgeView:
    """An edge of the sensing graph: ids a < b, the latest range and its age.

    weight: the robust loss's weight of this edge in (0, 1]; outlier: flagged as an outlier
    (both None until the engine reports them).
    """

    a: int
    b: int
    range_m: float
    std_m: float
    age_s: float
    weight: float | None = None
    outlier: bool | None = None


@dataclass(frozen=True)
class GraphView:
    t_ns: int
    radius_m: float
    edges: tuple[EdgeView, ...]


@dataclass(frozen=True)
class RobotEstimate:
    """One robot's estimate in the swarm frame; up is False once its link went silent."""

    id: int
    x_m: float
    y_m: float
    kind: Kind
    up: bool = True
    status: RobotStatus | None = None
    std_m: float | None = None


@dataclass(frozen=True)
class PlacedRobot:
    """A robot at a position (aligned estimate or truth), metres."""

    id: int
    x_m: float
    y_m: float


@dataclass(frozen=True)
class EstimateView:
    """The estimate of one tick, with its score when the source gives truth.

    aligned_to_truth: the estimate moved by the best rigid motion onto the truth; truth: the
    truth it was scored against (both None without truth, as are ale and rmse_m).
    """

    t_ns: int
    tick: int
    method: str
    robots: tuple[RobotEstimate, ...]
    iterations: int
    residual_m: float
    frame: Literal["swarm"] = "swarm"
    aligned_to_truth: tuple[PlacedRobot, ...] | None = None
    truth: tuple[PlacedRobot, ...] | None = None
    ale: float | None = None
    rmse_m: float | None = None


@dataclass(frozen=True)
class TickMessage:
    """The WebSocket message of one tick (`GET /api/v1/stream`), JSON-encoded; what the live
    page draws. `edges`: pairs [a, b] of the sensing graph between estimated robots;
    `aligned`: EstimateView.aligned_to_truth under the page's name."""

    t_ns: int
    tick: int
    method: str
    robots: tuple[RobotEstimate, ...]
    edges: tuple[tuple[int, int], ...]
    aligned: tuple[PlacedRobot, ...] | None
    truth: tuple[PlacedRobot, ...] | None
    ale: float | None
    rmse_m: float | None
    iterations: int
    residual_m: float
    type: Literal["tick"] = "tick"

    @classmethod
    def of(cls, view: EstimateView, edges: tuple[tuple[int, int], ...]) -> TickMessage:
        return cls(
            t_ns=view.t_ns,
            tick=view.tick,
            method=view.method,
            robots=view.robots,
            edges=edges,
            aligned=view.aligned_to_truth,
            truth=view.truth,
            ale=view.ale,
            rmse_m=view.rmse_m,
            iterations=view.iterations,
            residual_m=view.residual_m,
        )

    def to_json(self) -> str:
        """What `asdict` gives, built by hand: this runs every tick for every robot and
        edge, and `asdict`'s deep copy cost more than the rest of the publishing."""

        def robot(r: RobotEstimate) -> dict[str, Any]:
            return {"id": r.id, "x_m": r.x_m, "y_m": r.y_m, "kind": r.kind, "up": r.up,
                    "status": r.status, "std_m": r.std_m}  # fmt: skip

        def placed(rs: tuple[PlacedRobot, ...] | None) -> list[dict[str, Any]] | None:
            return None if rs is None else [{"id": r.id, "x_m": r.x_m, "y_m": r.y_m} for r in rs]

        return json.dumps(
            {
                "t_ns": self.t_ns,
                "tick": self.tick,
                "method": self.method,
                "robots": [robot(r) for r in self.robots],
                "edges": [list(e) for e in self.edges],
                "aligned": placed(self.aligned),
                "truth": placed(self.truth),
                "ale": self.ale,
                "rmse_m": self.rmse_m,
                "iterations": self.iterations,
                "residual_m": self.residual_m,
                "type": self.type,
            }
        )


@dataclass(frozen=True)
class AlePoint:
    t_ns: int
    ale: float


@dataclass(frozen=True)
class Traffic:
    """Totals since start (range reports that reached the engine, HEARTBEATs, ...)."""

    reads: int
    bytes: int
    ranges: int
    vehicle_heartbeats: int
    truth_samples: int
    packets: int
    lost: int


@dataclass(frozen=True)
class WebSocketFigures:
    clients: int
    published: int
    dropped: int


@dataclass(frozen=True)
class MetricsView:
    """Engine and traffic figures. ale/rmse_m: against the source's truth (None without);
    rejected: inputs refused, by kind (ingest's kinds, and the engine's as `engine_*`)."""

    ticks: int
    iterations: int
    residual_m: float
    ale: float | None
    rmse_m: float | None
    robots: int
    edges: int
    divergences: int
    counters: Traffic
    rejected: Mapping[str, int]
    websocket: WebSocketFigures
    ticking: TickTiming
    recording: RecordingStatus


@dataclass(frozen=True)
class SolverSettings:
    """Gains (fractions of a safe step) and the iteration schedule."""

    alpha: float
    beta: float
    iterations: int
    order: str


@dataclass(frozen=True)
class EngineSettings:
    """The engine's configuration, as `dcl_gcs.engine.EngineConfig` holds it."""

    method: str
    solver: SolverSettings
    radius_m: float
    edge_ttl_s: float
    init_span_m: float
    seed: int


@dataclass(frozen=True)
class ConfigUpdate:
    """What a client asked to change (`PUT /api/v1/engine/config`); None keeps the value."""

    method: str | None = None
    alpha: float | None = None
    beta: float | None = None
    iterations_per_tick: int | None = None
    radius_m: float | None = None
    edge_ttl_s: float | None = None


@dataclass(frozen=True)
class SessionInfoView:
    engine: EngineSettings
    iterations_per_tick: int
    tick_hz: float
    links: tuple[str, ...]
    recording: RecordingStatus
    version: str


ReplayAction = Literal["play", "pause", "speed", "seek"]


@dataclass(frozen=True)
class ReplayStatus:
    """A replay served by `dcl-gcs replay --serve`: its pace and where it is.

    position_s / length_s: seconds of recorded time since the recording's first tick;
    seeking: running as fast as it can to a requested time; finished: every event was fed
    (it waits there: seek back to watch again); method: of this run; run / runs: this run's
    number with `--methods`; source: the recording's file name.
    """

    playing: bool
    speed: float
    position_s: float
    length_s: float
    seeking: bool
    finished: bool
    method: str
    run: int = 1
    runs: int = 1
    source: str = ""


@dataclass(frozen=True)
class ReplayCommand:
    """What a client asked of a served replay (`POST /api/v1/replay`): play, pause, a new
    speed (`speed`, times real time) or a seek (`position_s`, as ReplayStatus)."""

    action: ReplayAction
    speed: float | None = None
    position_s: float | None = None
