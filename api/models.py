"""Request and response models of the HTTP API (pydantic; they never leave `api/`)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field


def _integral_float_to_int(value: Any) -> Any:
    """JSON Schema counts 3.0 as an integer; strict pydantic would not."""
    return int(value) if isinstance(value, float) and value.is_integer() else value


class Strict(BaseModel):
    model_config = ConfigDict(strict=True, extra="forbid")


class ErrorBody(BaseModel):
    detail: Any


class Health(BaseModel):
    status: Literal["ok", "degraded"]
    uptime_s: float
    ticks: int
    recording: dict[str, Any]
    problems: list[str]


class Ready(BaseModel):
    ready: bool
    reason: str


class Robot(BaseModel):
    id: int
    kind: Literal["UGV", "UAV"]
    up: bool
    last_seen_s: float | None
    link: dict[str, Any]


class Edge(BaseModel):
    a: int
    b: int
    range_m: float
    std_m: float
    age_s: float


class Graph(BaseModel):
    t_ns: int
    radius_m: float
    edges: list[Edge]


class Position(BaseModel):
    id: int
    x_m: float
    y_m: float
    kind: Literal["UGV", "UAV"]


class Estimates(BaseModel):
    t_ns: int
    tick: int
    method: str
    frame: Literal["swarm"]
    robots: list[Position]
    aligned_to_truth: list[Position] | None = Field(
        description="the estimate moved by the best rigid motion onto the truth, when the source gives truth"
    )


class AlePoint(BaseModel):
    t_ns: int
    ale: float


class Metrics(BaseModel):
    ticks: int
    iterations: int
    residual_m: float
    ale: float | None
    rmse_m: float | None
    robots: int
    edges: int
    divergences: int
    counters: dict[str, int]
    rejected: dict[str, int]
    websocket: dict[str, int]


class SessionInfo(BaseModel):
    engine: dict[str, Any]
    iterations_per_tick: int
    tick_hz: float
    links: list[str]
    recording: dict[str, Any]
    version: str


# The registered methods (dcl_gcs.methods.METHODS; a test keeps the two in step).
MethodName = Literal["baseline", "emitter", "s1", "dcl-sparse", "central", "dcl-mds"]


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


class Recording(BaseModel):
    active: bool
    path: str | None
    ok: bool
    error: str | None
    messages: int
