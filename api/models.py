"""Request and response models of the HTTP API (pydantic; they never leave `api/`).

Each response model mirrors a frozen view of `api.views` field for field (a test keeps them
in step); FastAPI validates the view a route returns against its `response_model`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from api.views import HealthStatus, Kind, ReplayAction, RobotStatus
from dcl_gcs.methods import METHODS

if TYPE_CHECKING:
    MethodName = str  # a Literal built at run time below; mypy cannot see through it
else:
    # The registered methods' names (the registry's keys: no solver is imported for them).
    MethodName = Literal[tuple(METHODS)]


def _integral_float_to_int(value: Any) -> Any:
    """JSON Schema counts 3.0 as an integer; strict pydantic would not."""
    return int(value) if isinstance(value, float) and value.is_integer() else value


class Strict(BaseModel):
    model_config = ConfigDict(strict=True, extra="forbid", allow_inf_nan=False)


class ErrorBody(BaseModel):
    detail: str


class Problem(BaseModel):
    """One reason a request was refused: where (`loc`) and why; never the input itself."""

    loc: list[str | int]
    msg: str
    type: str


class ValidationErrorBody(BaseModel):
    detail: list[Problem]


class RecordingStatus(BaseModel):
    active: bool
    path: str | None
    ok: bool
    error: str | None
    messages: int
    bytes: int
    parts: int
    dir_bytes: int
    budget_bytes: int | None


class TickTiming(BaseModel):
    late_ticks: int
    overrun_ticks: int
    skipped_ticks: int
    budget_s: float
    last_s: float | None
    p50_s: float | None
    p99_s: float | None
    max_s: float | None


class Health(BaseModel):
    status: HealthStatus
    uptime_s: float
    ticks: int
    recording: RecordingStatus
    ticking: TickTiming
    problems: list[str]


class Ready(BaseModel):
    ready: bool
    reason: str


class LinkShare(BaseModel):
    packets: int
    lost: int
    loss_pct: float


class VehicleLink(BaseModel):
    mav_type: int | None
    packets: int
    lost: int
    loss_pct: float
    out_of_order: int
    rate_hz: float
    ranges: int
    altitude_m: float | None
    crc_errors: int
    unknown_messages: int
    signing_accepted: int
    signing_rejected: int
    rejected: dict[str, int]
    links: dict[str, LinkShare]


class Link(BaseModel):
    name: str = Field(description="the link's URL, as configured (e.g. udpin:0.0.0.0:14550)")
    up: bool = Field(description="heard from within down_after_s")
    vehicles: int = Field(description="vehicles heard on this link")
    vehicles_up: int
    reads: int = Field(description="datagrams or stream chunks read")
    bytes: int
    packets: int = Field(description="valid MAVLink packets decoded")
    lost: int = Field(description="packets lost, from sequence gaps")
    loss_pct: float
    rate_hz: float = Field(description="valid packets per second, recent")
    last_seen_s: float | None
    noise_bytes: int = Field(description="bytes that were not part of a frame")
    crc_errors: int
    unknown_messages: int
    signing_accepted: int
    signing_rejected: int
    rejected: dict[str, int] = Field(description="frames refused on this link, by kind")
    dropped_frames: int = Field(description="frames the link could not send")
    dropped_bytes: int


class Robot(BaseModel):
    id: int
    kind: Kind
    up: bool
    last_seen_s: float | None
    link: VehicleLink | None
    status: RobotStatus | None = Field(description="what the engine says of it (None: not yet)")
    std_m: float | None = Field(description="1-sigma position uncertainty (None: not yet)")


class Edge(BaseModel):
    a: int
    b: int
    range_m: float
    std_m: float
    age_s: float
    weight: float | None = Field(description="robust-loss weight in (0, 1] (None: not yet)")
    outlier: bool | None = Field(description="flagged as an outlier (None: not yet)")


class Graph(BaseModel):
    t_ns: int
    radius_m: float
    edges: list[Edge]


class RobotEstimate(BaseModel):
    id: int
    x_m: float
    y_m: float
    kind: Kind
    up: bool
    status: RobotStatus | None
    std_m: float | None


class PlacedRobot(BaseModel):
    id: int
    x_m: float
    y_m: float


class Estimates(BaseModel):
    t_ns: int
    tick: int
    method: str
    robots: list[RobotEstimate]
    iterations: int
    residual_m: float
    frame: Literal["swarm"]
    aligned_to_truth: list[PlacedRobot] | None = Field(
        description="the estimate moved by the best rigid motion onto the truth, when the source gives truth"
    )
    truth: list[PlacedRobot] | None
    ale: float | None
    rmse_m: float | None


class TickMessage(BaseModel):
    """The WebSocket stream's message, one per tick (`api.views.TickMessage`)."""

    t_ns: int
    tick: int
    method: str
    robots: list[RobotEstimate]
    edges: list[tuple[int, int]]
    aligned: list[PlacedRobot] | None
    truth: list[PlacedRobot] | None
    ale: float | None
    rmse_m: float | None
    iterations: int
    residual_m: float
    type: Literal["tick"]


class PlacedColumns(BaseModel):
    ids: list[int]
    x_m: list[float | None]
    y_m: list[float | None]


class TickColumns(BaseModel):
    """The stream's lean form, one per tick (`/api/v1/stream?format=columns`, built by
    `api.columns.ColumnStream`): per-robot columns in `ids` order; `edges` flat
    [a0, b0, a1, b1, ...] robot ids, null when unchanged since the last message that had them
    (sent when they change and at least once a second)."""

    type: Literal["tick"]
    format: Literal["columns"]
    t_ns: int
    tick: int
    method: str
    iterations: int
    residual_m: float
    ale: float | None
    rmse_m: float | None
    ids: list[int]
    x_m: list[float | None]
    y_m: list[float | None]
    std_m: list[float | None] | None = Field(description="null where the engine did not assess it")
    status: list[RobotStatus | None] | None
    up: list[bool]
    uav: list[int] = Field(description="ids of the UAVs among `ids`")
    edges: list[int] | None
    aligned: PlacedColumns | None
    truth: PlacedColumns | None


class AlePoint(BaseModel):
    t_ns: int
    ale: float


class Traffic(BaseModel):
    reads: int
    bytes: int
    ranges: int
    vehicle_heartbeats: int
    truth_samples: int
    packets: int
    lost: int


class WebSocketFigures(BaseModel):
    clients: int
    published: int
    dropped: int


class Metrics(BaseModel):
    ticks: int
    iterations: int
    residual_m: float
    ale: float | None
    rmse_m: float | None
    robots: int
    edges: int
    divergences: int
    counters: Traffic
    rejected: dict[str, int]
    websocket: WebSocketFigures
    ticking: TickTiming
    recording: RecordingStatus


class SolverSettings(BaseModel):
    alpha: float
    beta: float
    iterations: int
    order: str


class EngineSettings(BaseModel):
    method: str
    solver: SolverSettings
    radius_m: float
    edge_ttl_s: float
    init_span_m: float
    seed: int


class SessionInfo(BaseModel):
    engine: EngineSettings
    iterations_per_tick: int
    tick_hz: float
    links: list[str]
    recording: RecordingStatus
    version: str


class ConfigChange(Strict):
    """Fields to change; the others keep their values."""

    method: MethodName | None = None
    alpha: float | None = Field(default=None, gt=0, lt=2)
    beta: float | None = Field(default=None, ge=0, lt=2)
    # an integer as JSON Schema means it: 3 and 3.0 pass; 2.5, "3" and true are 422s
    # (the constraints must come before the validator to reach the OpenAPI document)
    iterations_per_tick: (
        Annotated[int, Field(ge=1, le=1000), BeforeValidator(_integral_float_to_int)] | None
    ) = None
    radius_m: float | None = Field(default=None, gt=0, le=1e5)
    edge_ttl_s: float | None = Field(default=None, gt=0, le=3600)


class ReplayStatus(BaseModel):
    playing: bool
    speed: float
    position_s: float
    length_s: float
    seeking: bool
    finished: bool
    method: str
    run: int
    runs: int
    source: str


class ReplayCommand(Strict):
    """play, pause, speed (with `speed`, times real time) or seek (with `position_s`, s
    since the recording's first tick)."""

    action: ReplayAction
    speed: float | None = Field(default=None, gt=0, le=1000)
    position_s: float | None = Field(default=None, ge=0, le=1e7)
