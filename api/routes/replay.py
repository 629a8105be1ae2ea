"""Replay routes (`dcl-gcs replay --serve` only; a 404 elsewhere): where the replay is, and
play, pause, speed and seek.

Steering a replay changes what is shown, not a vehicle or a recording, so it needs the
token only when the service has one (a replay is usually served without); the Host and
Origin checks of `api.middleware` apply as everywhere.
"""

from __future__ import annotations

from fastapi import APIRouter, Depends, HTTPException, status

from api import models
from api.routes.deps import E400, E401, E404, E422, BackendDep, Responses
from api.security import ApiSecurity, OpenRead, TokenGuard
from api.views import ReplayCommand, ReplayStatus

NOT_A_REPLAY = "not a replay: these routes exist under dcl-gcs replay --serve"


def replay(b: BackendDep) -> ReplayStatus:
    found = b.replay()
    if found is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, NOT_A_REPLAY)
    return found


def command(b: BackendDep, cmd: models.ReplayCommand) -> ReplayStatus:
    if b.replay() is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, NOT_A_REPLAY)
    return b.replay_command(ReplayCommand(**cmd.model_dump()))


def router(security: ApiSecurity, read_errors: Responses) -> APIRouter:
    read_guard = TokenGuard(security.token) if security.protect_reads else OpenRead()
    write_guard = TokenGuard(security.token) if security.token else OpenRead()
    r = APIRouter(prefix="/api/v1", responses={**read_errors, **E404}, tags=["replay"])
    r.add_api_route(
        "/replay",
        replay,
        response_model=models.ReplayStatus,
        dependencies=[Depends(read_guard)],
        summary="The served replay: playing or paused, speed, position and length",
    )
    r.add_api_route(
        "/replay",
        command,
        methods=["POST"],
        response_model=models.ReplayStatus,
        dependencies=[Depends(write_guard)],
        responses={**E400, **E401, **E422},
        summary="Play, pause, change the speed or seek (token when the service has one)",
    )
    return r
