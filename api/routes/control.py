"""Control routes: change the engine, reset it, start and stop recording (bearer token)."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from api import models
from api.routes.deps import E400, E401, E403, E413, E422, BackendDep, Responses
from api.security import ApiSecurity, TokenGuard
from api.views import ConfigUpdate, RecordingStatus, SessionInfoView


def configure(b: BackendDep, change: models.ConfigChange) -> SessionInfoView:
    return b.configure(ConfigUpdate(**change.model_dump()))


def reset(b: BackendDep) -> SessionInfoView:
    return b.reset()


def start_recording(b: BackendDep) -> RecordingStatus:
    return b.start_recording()


def stop_recording(b: BackendDep) -> RecordingStatus:
    return b.stop_recording()


def router(security: ApiSecurity, errors: Responses) -> APIRouter:
    r = APIRouter(
        prefix="/api/v1",
        dependencies=[Depends(TokenGuard(security.token))],
        responses={**errors, **E401, **E403, **E400},
        tags=["control"],
    )
    r.add_api_route(
        "/engine/config",
        configure,
        methods=["PUT"],
        response_model=models.SessionInfo,
        responses={**E413, **E422},
        summary="Change the method or its parameters (token)",
    )
    r.add_api_route(
        "/engine/reset",
        reset,
        methods=["POST"],
        response_model=models.SessionInfo,
        summary="Forget robots, edges and estimates (token)",
    )
    r.add_api_route(
        "/recording/start",
        start_recording,
        methods=["POST"],
        response_model=models.RecordingStatus,
        summary="Start a new recording file (token)",
    )
    r.add_api_route(
        "/recording/stop",
        stop_recording,
        methods=["POST"],
        response_model=models.RecordingStatus,
        summary="Finish the current recording (token)",
    )
    return r
