"""uvicorn on the service's event loop, without its own signal handling (the command owns
SIGINT/SIGTERM), with small kernel send buffers.

    http = HttpServer(app, "127.0.0.1", 8000)
    await http.start()        # raises ConfigError if it cannot listen
    ...
    await http.stop()
"""

from __future__ import annotations

import asyncio
import contextlib
import socket
from collections.abc import Iterator
from typing import Any

from dcl_gcs.errors import ConfigError

# Kernel send buffer of every HTTP/WebSocket connection (accepted sockets inherit it from the
# listener). Linux otherwise grows it to 4 MiB, which holds a minute of ticks for a stalled
# client before the hub's drop-oldest queue ever sees it fall behind.
SEND_BUFFER_BYTES = 32 * 1024


class HttpServer:
    def __init__(self, app: Any, host: str, port: int) -> None:
        import uvicorn

        class Quiet(uvicorn.Server):
            @contextlib.contextmanager
            def capture_signals(self) -> Iterator[None]:
                yield

        self.server = Quiet(
            uvicorn.Config(
                app,
                host=host,
                port=port,
                log_level="warning",
                ws="websockets-sansio",
                # every client gets the same bytes of a tick's message: per-message deflate
                # would compress it again for each client (1.5 ms of CPU per client per
                # tick at 200 robots), for a third of the bytes
                ws_per_message_deflate=False,
                lifespan="off",
                timeout_graceful_shutdown=2,
            )
        )
        self.task: asyncio.Task[None] | None = None

    async def _serve(self) -> None:
        try:
            await self.server.serve()
        except SystemExit:  # uvicorn exits when it cannot bind; the loop must not die of it
            cfg = self.server.config
            raise ConfigError(
                f"HTTP server cannot listen on {cfg.host}:{cfg.port} (address in use?)"
            ) from None

    async def start(self) -> None:
        self.task = asyncio.create_task(self._serve())
        while not self.server.started:
            if self.task.done():
                exc = self.task.exception()
                raise ConfigError(f"HTTP server failed to start: {exc or 'port in use?'}")
            await asyncio.sleep(0.01)
        for s in self.server.servers:
            for sock in s.sockets:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SEND_BUFFER_BYTES)

    @property
    def port(self) -> int:
        for s in self.server.servers:
            for sock in s.sockets:
                return int(sock.getsockname()[1])
        return 0

    async def stop(self) -> None:
        self.server.should_exit = True
        if self.task is not None:
            with contextlib.suppress(asyncio.CancelledError):
                await self.task
