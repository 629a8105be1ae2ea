"""ASGI middleware in front of every route: the Host allow-list, the WebSocket Origin check
and the request-body limit (see `api.security.ApiSecurity`).

- HTTP: a Host not allowed is a 400; a declared Content-Length above the limit is a 413 at
  once, before the app reads anything; a body without a length (chunked) is counted as it
  is read and refused with a 413 when it passes the limit.
- WebSocket: a Host or Origin not allowed closes the handshake with 1008 (policy).
"""

from __future__ import annotations

import json
import logging

from fastapi import HTTPException, status
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from api.security import ApiSecurity

log = logging.getLogger(__name__)


class BodyTooLarge(HTTPException):
    """Raised while a body is read (FastAPI re-raises HTTPExceptions from body parsing)."""

    def __init__(self, limit: int) -> None:
        super().__init__(
            status.HTTP_413_CONTENT_TOO_LARGE, f"request body larger than {limit} bytes"
        )


def _header(scope: Scope, name: bytes) -> str | None:
    for key, value in scope.get("headers", ()):
        if key.lower() == name:
            return str(value.decode("latin-1"))
    return None


class Counters:
    """Requests refused by the middleware, by reason (shown in /metrics as rejected)."""

    def __init__(self) -> None:
        self.bad_host = 0
        self.bad_origin = 0
        self.body_too_large = 0

    def as_pairs(self) -> tuple[tuple[str, int], ...]:
        return (
            ("http_bad_host", self.bad_host),
            ("http_bad_origin", self.bad_origin),
            ("http_body_too_large", self.body_too_large),
        )


class GuardMiddleware:
    def __init__(self, app: ASGIApp, security: ApiSecurity, counters: Counters) -> None:
        self.app = app
        self.security = security
        self.counters = counters

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http":
            await self._http(scope, receive, send)
        elif scope["type"] == "websocket":
            await self._websocket(scope, receive, send)
        else:
            await self.app(scope, receive, send)

    async def _http(self, scope: Scope, receive: Receive, send: Send) -> None:
        sec = self.security
        if not sec.host_allowed(_header(scope, b"host") or ""):
            self.counters.bad_host += 1
            await _json(send, status.HTTP_400_BAD_REQUEST, "this Host is not served here")
            return
        length = _header(scope, b"content-length")
        if length is not None:
            if not length.strip().isdigit():
                await _json(send, status.HTTP_400_BAD_REQUEST, "malformed Content-Length")
                return
            if int(length) > sec.max_body_bytes:
                self.counters.body_too_large += 1
                await _json(
                    send,
                    status.HTTP_413_CONTENT_TOO_LARGE,
                    f"request body larger than {sec.max_body_bytes} bytes",
                )
                return
        seen = 0

        async def counted() -> Message:
            nonlocal seen
            msg = await receive()
            if msg["type"] == "http.request":
                seen += len(msg.get("body", b""))
                if seen > sec.max_body_bytes:
                    self.counters.body_too_large += 1
                    raise BodyTooLarge(sec.max_body_bytes)
            return msg

        await self.app(scope, counted, send)

    async def _websocket(self, scope: Scope, receive: Receive, send: Send) -> None:
        host = _header(scope, b"host") or ""
        ok_host = self.security.host_allowed(host)
        ok_origin = self.security.origin_allowed(_header(scope, b"origin"), host)
        if ok_host and ok_origin:
            await self.app(scope, receive, send)
            return
        if ok_host:
            self.counters.bad_origin += 1
        else:
            self.counters.bad_host += 1
        log.info(
            "WebSocket refused: host %r allowed %s, origin allowed %s", host, ok_host, ok_origin
        )
        reason = "origin not allowed" if ok_host else "host not allowed"
        await receive()  # websocket.connect
        await send({"type": "websocket.close", "code": 1008, "reason": reason})


async def _json(send: Send, code: int, detail: str) -> None:
    body = json.dumps({"detail": detail}).encode()
    await send(
        {
            "type": "http.response.start",
            "status": code,
            "headers": [
                (b"content-type", b"application/json"),
                (b"content-length", str(len(body)).encode()),
                (b"connection", b"close"),
            ],
        }
    )
    await send({"type": "http.response.body", "body": body})
