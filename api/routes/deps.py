"""What the routes share: the backend, the hub and the security settings of the app, and
the documented error responses."""

from __future__ import annotations

from typing import Annotated, Any, cast

from fastapi import Depends, FastAPI, Request

from api.backend import Backend
from api.hub import Hub
from api.middleware import Counters
from api.models import ErrorBody, Ready, ValidationErrorBody
from api.security import ApiSecurity

Responses = dict[int | str, dict[str, Any]]
E400: Responses = {400: {"model": ErrorBody, "description": "a value the engine refuses"}}
E401: Responses = {401: {"model": ErrorBody, "description": "missing or wrong bearer token"}}
E403: Responses = {
    403: {"model": ErrorBody, "description": "no token configured: changes disabled"}
}
E404: Responses = {404: {"model": ErrorBody, "description": "no such item"}}
E413: Responses = {413: {"model": ErrorBody, "description": "request body over the limit"}}
E422: Responses = {
    422: {"model": ValidationErrorBody, "description": "request does not match the schema"}
}
E503: Responses = {503: {"model": Ready, "description": "not ready yet"}}
# Every route: a Host not in the allow-list.
EHOST: Responses = {400: {"model": ErrorBody, "description": "Host not allowed, or bad request"}}


class AppState:
    """What create_app puts on `app.state.dcl` for the routes."""

    def __init__(
        self, backend: Backend, hub: Hub, security: ApiSecurity, counters: Counters
    ) -> None:
        self.backend = backend
        self.hub = hub
        self.security = security
        self.counters = counters


def attach(app: FastAPI, state: AppState) -> None:
    app.state.dcl = state


def state_of(app: Any) -> AppState:
    return cast(AppState, app.state.dcl)


def _backend(request: Request) -> Backend:
    return state_of(request.app).backend


def _state(request: Request) -> AppState:
    return state_of(request.app)


BackendDep = Annotated[Backend, Depends(_backend)]
StateDep = Annotated[AppState, Depends(_state)]
