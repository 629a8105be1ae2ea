"""The FastAPI application: versioned REST routes, the WebSocket stream and the live page.

app = create_app(backend, hub, ApiSecurity(token=..., protect_reads=...))

The routes live in `api.routes` (read, control, replay, stream, page); the Host, Origin and body
checks in `api.middleware`; the settings in `api.security.ApiSecurity`.
"""

from __future__ import annotations

from fastapi import FastAPI

from api import errors
from api.backend import Backend
from api.hub import Hub
from api.middleware import Counters, GuardMiddleware
from api.routes import control, page, read, replay, stream
from api.routes.deps import E401, E403, EHOST, AppState, Responses, attach
from api.security import ApiSecurity
from dcl_gcs import __version__


def create_app(backend: Backend, hub: Hub, sec: ApiSecurity) -> FastAPI:
    """The app over `backend`, guarded as `sec` says."""
    app = FastAPI(
        title="dcl-gcs",
        version=__version__,
        description="Range-only swarm localization ground station: estimates, graph, robots, metrics.",
    )
    counters = Counters()
    attach(app, AppState(backend, hub, sec, counters))
    errors.install(app)
    read_errors: Responses = {**EHOST, **E401, **E403} if sec.protect_reads else dict(EHOST)
    app.include_router(read.router(sec, read_errors))
    app.include_router(control.router(sec, dict(EHOST)))
    app.include_router(replay.router(sec, read_errors))
    app.include_router(stream.router())
    page.install(app)
    app.add_middleware(GuardMiddleware, security=sec, counters=counters)
    return app
