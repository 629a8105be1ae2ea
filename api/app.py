"""The FastAPI application: versioned REST routes, the WebSocket stream and the live page.

create_app(backend, hub, token=None, protect_reads=False) -> FastAPI
"""

from __future__ import annotations

import asyncio
import logging
from pathlib import Path
from typing import Any

from fastapi import (
    APIRouter,
    Depends,
    FastAPI,
    HTTPException,
    Request,
    WebSocket,
    WebSocketDisconnect,
    status,
)
from fastapi.responses import HTMLResponse, JSONResponse, PlainTextResponse
from fastapi.staticfiles import StaticFiles

from api.auth import OpenRead, TokenGuard
from api.backend import Backend
from api.hub import Hub
from api.models import (
    AlePoint,
    ConfigChange,
    ErrorBody,
    Estimates,
    Graph,
    Health,
    Metrics,
    Ready,
    Recording,
    Robot,
    SessionInfo,
)
from dcl_gcs import __version__
from dcl_gcs.errors import DclError

log = logging.getLogger(__name__)

Responses = dict[int | str, dict[str, Any]]
E401: Responses = {401: {"model": ErrorBody, "description": "missing or wrong bearer token"}}
E403: Responses = {
    403: {"model": ErrorBody, "description": "no token configured: changes disabled"}
}
E404: Responses = {404: {"model": ErrorBody, "description": "no such item"}}
E400: Responses = {
    400: {"model": ErrorBody, "description": "malformed body or a value the engine refuses"}
}
E422: Responses = {422: {"model": ErrorBody, "description": "request does not match the schema"}}
E503: Responses = {503: {"model": Ready, "description": "not ready yet"}}


def create_app(
    backend: Backend, hub: Hub, token: str | None = None, protect_reads: bool = False
) -> FastAPI:
    guard = TokenGuard(token)
    read_guard = guard if protect_reads else OpenRead()
    read_errors: Responses = {**E401, **E403} if protect_reads else {}
    write_errors: Responses = {**E401, **E403, **E400, **E422}

    app = FastAPI(
        title="dcl-gcs",
        version=__version__,
        description="Range-only swarm localization ground station: estimates, graph, robots, metrics.",
    )

    @app.exception_handler(DclError)
    async def _dcl_error(request: Request, exc: DclError) -> JSONResponse:
        return JSONResponse({"detail": str(exc)}, status_code=400)

    v1 = APIRouter(prefix="/api/v1", dependencies=[Depends(read_guard)], responses=read_errors)

    @v1.get(
        "/health", response_model=Health, summary="Liveness and problems (recording failures, ...)"
    )
    def health() -> dict[str, Any]:
        return backend.health()

    @v1.get(
        "/ready",
        response_model=Ready,
        responses=E503,
        summary="Ready once links are open and ticks run",
    )
    def ready() -> Any:
        ok, reason = backend.ready()
        if not ok:
            return JSONResponse({"ready": False, "reason": reason}, status_code=503)
        return {"ready": True, "reason": reason}

    @v1.get(
        "/robots", response_model=list[Robot], summary="Every known robot with its link statistics"
    )
    def robots() -> list[dict[str, Any]]:
        return backend.robots()

    @v1.get("/robots/{robot_id}", response_model=Robot, responses=E404, summary="One robot")
    def robot(robot_id: int) -> dict[str, Any]:
        for r in backend.robots():
            if r["id"] == robot_id:
                return r
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"robot {robot_id} is not known")

    @v1.get(
        "/graph", response_model=Graph, summary="The sensing graph: edges with latest range and age"
    )
    def graph() -> dict[str, Any]:
        return backend.graph()

    @v1.get(
        "/estimates",
        response_model=Estimates,
        summary="Latest estimate per robot (swarm frame, and aligned to truth when known)",
    )
    def estimates() -> dict[str, Any]:
        return backend.estimates()

    @v1.get(
        "/metrics",
        response_model=Metrics,
        summary="ALE/RMSE (with truth), iterations, residual, rejection counters",
    )
    def metrics() -> dict[str, Any]:
        return backend.metrics()

    @v1.get(
        "/metrics/history",
        response_model=list[AlePoint],
        summary="ALE over the last ticks (needs truth from the source; oldest first)",
    )
    def history() -> list[dict[str, Any]]:
        return backend.ale_history()

    @v1.get("/session", response_model=SessionInfo, summary="Configuration and recording file")
    def session() -> dict[str, Any]:
        return backend.session()

    w = APIRouter(prefix="/api/v1", dependencies=[Depends(guard)], responses=write_errors)

    @w.put(
        "/engine/config",
        response_model=SessionInfo,
        summary="Change the method or its parameters (token)",
    )
    def configure(change: ConfigChange) -> dict[str, Any]:
        return backend.configure(change.model_dump(exclude_none=True))

    @w.post(
        "/engine/reset",
        response_model=SessionInfo,
        summary="Forget robots, edges and estimates (token)",
    )
    def reset() -> dict[str, Any]:
        backend.reset()
        return backend.session()

    @w.post(
        "/recording/start", response_model=Recording, summary="Start a new recording file (token)"
    )
    def start_recording() -> dict[str, Any]:
        return backend.start_recording()

    @w.post(
        "/recording/stop", response_model=Recording, summary="Finish the current recording (token)"
    )
    def stop_recording() -> dict[str, Any]:
        return backend.stop_recording()

    app.include_router(v1)
    app.include_router(w)

    @app.get(
        "/metrics",
        response_class=PlainTextResponse,
        dependencies=[Depends(read_guard)],
        responses=read_errors,
        summary="Prometheus text exposition",
    )
    def prometheus() -> str:
        return backend.prometheus()

    static = Path(__file__).parent / "static"

    @app.get("/", response_class=HTMLResponse, include_in_schema=False)
    def page() -> str:
        return (static / "index.html").read_text()

    app.mount("/static", StaticFiles(directory=str(static)), name="static")

    @app.websocket("/api/v1/stream")
    async def stream(ws: WebSocket) -> None:
        if protect_reads and token is not None and ws.query_params.get("token") != token:
            await ws.close(code=1008)
            return
        await ws.accept()
        sub = hub.subscribe()
        try:
            await _pump(ws, sub)
        finally:
            hub.unsubscribe(sub)

    return app


async def _pump(ws: WebSocket, sub: Any) -> None:
    """Send queued messages until the client leaves (a receive watcher sees it go)."""

    async def sender() -> None:
        while True:
            text = await sub.queue.get()
            await ws.send_text(text)
            sub.sent += 1

    async def watcher() -> None:
        while True:
            msg = await ws.receive()
            if msg["type"] == "websocket.disconnect":
                return

    tasks = [asyncio.create_task(sender()), asyncio.create_task(watcher())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
