"""Read routes: the views of the service, and the Prometheus exposition."""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Literal

from fastapi import APIRouter, Depends, HTTPException, Response, status
from fastapi.responses import PlainTextResponse

from api import models, prometheus
from api.routes.deps import E404, E503, BackendDep, Responses, StateDep
from api.security import ApiSecurity, OpenRead, TokenGuard
from api.views import (
    AlePoint,
    EstimateView,
    GraphView,
    Health,
    LinkView,
    MetricsView,
    Ready,
    RobotView,
    SessionInfoView,
)


def health(b: BackendDep) -> Health:
    return b.health()


def ready(b: BackendDep, response: Response) -> Ready:
    view = b.ready()
    if not view.ready:
        response.status_code = status.HTTP_503_SERVICE_UNAVAILABLE
    return view


def robots(b: BackendDep) -> list[RobotView]:
    return b.robots()


def robot(b: BackendDep, robot_id: int) -> RobotView:
    for r in b.robots():
        if r.id == robot_id:
            return r
    raise HTTPException(status.HTTP_404_NOT_FOUND, f"robot {robot_id} is not known")


def links(b: BackendDep) -> list[LinkView]:
    return b.links()


def graph(b: BackendDep) -> GraphView:
    return b.graph()


def estimates(b: BackendDep) -> EstimateView:
    return b.estimates()


def _metrics(s: StateDep) -> MetricsView:
    m = s.backend.metrics()
    return replace(m, rejected={**m.rejected, **dict(s.counters.as_pairs())})


def metrics(s: StateDep) -> MetricsView:
    return _metrics(s)


def history(b: BackendDep) -> list[AlePoint]:
    return b.ale_history()


def session(b: BackendDep) -> SessionInfoView:
    return b.session()


def stream_schema(format: Literal["tick", "columns"] = "tick") -> dict[str, Any]:
    """The JSON Schema of the WebSocket stream's message (`api.views.TickMessage`), or with
    `format=columns` of its lean form (`api.columns`)."""
    model = models.TickColumns if format == "columns" else models.TickMessage
    return model.model_json_schema()


def exposition(s: StateDep) -> PlainTextResponse:
    text = prometheus.render(_metrics(s), s.backend.health(), s.backend.links())
    return PlainTextResponse(text, media_type=prometheus.CONTENT_TYPE)


TEXT: Responses = {
    200: {
        "description": "Prometheus text format 0.0.4",
        "content": {"text/plain": {"schema": {"type": "string"}}},
    }
}


def router(security: ApiSecurity, errors: Responses) -> APIRouter:
    """The read routes; they need the token only with `security.protect_reads`."""
    guard = TokenGuard(security.token) if security.protect_reads else OpenRead()
    r = APIRouter(dependencies=[Depends(guard)], responses=errors, tags=["read"])
    v1 = "/api/v1"
    r.add_api_route(
        v1 + "/health",
        health,
        response_model=models.Health,
        summary="Liveness and problems (recording, tick overruns, robots not localized)",
    )
    r.add_api_route(
        v1 + "/ready",
        ready,
        response_model=models.Ready,
        responses=E503,
        summary="Ready once links are open and ticks run",
    )
    r.add_api_route(
        v1 + "/robots",
        robots,
        response_model=list[models.Robot],
        summary="Every known robot with its link statistics",
    )
    r.add_api_route(
        v1 + "/robots/{robot_id}",
        robot,
        response_model=models.Robot,
        responses=E404,
        summary="One robot",
    )
    r.add_api_route(
        v1 + "/links",
        links,
        response_model=list[models.Link],
        summary="Every link: reads, valid packets, loss, CRC errors and rejects by kind",
    )
    r.add_api_route(
        v1 + "/graph",
        graph,
        response_model=models.Graph,
        summary="The sensing graph: edges with latest range and age",
    )
    r.add_api_route(
        v1 + "/estimates",
        estimates,
        response_model=models.Estimates,
        summary="Latest estimate per robot (swarm frame, and aligned to truth when known)",
    )
    r.add_api_route(
        v1 + "/metrics",
        metrics,
        response_model=models.Metrics,
        summary="ALE/RMSE (with truth), iterations, residual, ticks, rejection counters",
    )
    r.add_api_route(
        v1 + "/metrics/history",
        history,
        response_model=list[models.AlePoint],
        summary="ALE over the last ticks (needs truth from the source; oldest first)",
    )
    r.add_api_route(
        v1 + "/session",
        session,
        response_model=models.SessionInfo,
        summary="Configuration and recording file",
    )
    r.add_api_route(
        v1 + "/stream/schema",
        stream_schema,
        response_model=dict[str, Any],
        summary="JSON Schema of the WebSocket stream's tick message (/api/v1/stream)",
    )
    r.add_api_route(
        "/metrics",
        exposition,
        response_model=None,  # text; its errors stay JSON (so documented)
        responses=TEXT,
        summary="Prometheus text exposition",
    )
    return r
