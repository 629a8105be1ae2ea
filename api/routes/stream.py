"""The WebSocket stream: one `TickMessage` (JSON) per tick, from the hub; its JSON Schema
is served at `GET /api/v1/stream/schema`. `?format=columns` streams the lean form the console
page reads instead (`api.columns`; its schema at `/api/v1/stream/schema?format=columns`); an
unknown format closes the handshake with 1008.

With protected reads a client gives the token as `?token=` (what a browser can do) or as an
`Authorization: Bearer` header; a wrong or missing one closes the handshake with 1008. Host
and Origin are checked before this (`api.middleware`).
"""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, WebSocket, WebSocketDisconnect

from api.hub import FORMATS, Subscriber
from api.routes.deps import state_of
from api.security import token_matches


def _given_token(ws: WebSocket) -> str | None:
    query = ws.query_params.get("token")
    if query is not None:
        return query
    scheme, _, value = ws.headers.get("authorization", "").partition(" ")
    return value.strip() if scheme.lower() == "bearer" else None


async def stream(ws: WebSocket) -> None:
    state = state_of(ws.app)
    sec = state.security
    form = ws.query_params.get("format", "tick")
    if form not in FORMATS or (
        sec.protect_reads and not token_matches(_given_token(ws), sec.token)
    ):
        await ws.close(code=1008)
        return
    await ws.accept()
    sub = state.hub.subscribe(form)
    try:
        await _pump(ws, sub)
    finally:
        state.hub.unsubscribe(sub)


async def _pump(ws: WebSocket, sub: Subscriber) -> None:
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


def router() -> APIRouter:
    r = APIRouter()
    r.add_api_websocket_route("/api/v1/stream", stream)
    return r
