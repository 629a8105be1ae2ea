"""The live service: MAVLink links in, the engine ticking, the API and the recorder out.

service = Service(config)
await service.run(stop)          # until `stop` is set; then links closed, recording finished
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import socket
import time
from collections.abc import Callable, Hashable, Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from api.app import create_app
from api.auth import load_token
from api.hub import Hub
from bridges.downlink import DownlinkEncoder
from bridges.ingest import Ingest, IngestConfig
from bridges.links import Link, open_link
from bridges.signing import load_key
from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.session import Scored, Session
from dcl_gcs.engine import Localizer
from dcl_gcs.errors import ConfigError
from dcl_gcs.events import Estimate
from logs.recorder import Recorder, session_path

log = logging.getLogger(__name__)

# Kernel send buffer of every HTTP/WebSocket connection (accepted sockets inherit it from the
# listener). Linux otherwise grows it to 4 MiB, which holds a minute of ticks for a stalled
# client before the hub's drop-oldest queue ever sees it fall behind.
SEND_BUFFER_BYTES = 32 * 1024


def tick_message(
    session: Session, est: Estimate, score: Scored | None, now_ns: int
) -> dict[str, Any]:
    """The WebSocket message of one tick (also what the live page draws)."""
    up = {v["system_id"]: v["up"] for v in session.vehicles(now_ns)}
    uav = set(est.uav_ids)
    ids = est.robot_ids
    index = {r: k for k, r in enumerate(ids)}
    edges = [[e.a, e.b] for e in session.engine.edges(now_ns) if e.a in index and e.b in index]
    return {
        "type": "tick",
        "t_ns": est.t_ns,
        "tick": est.tick,
        "method": est.method,
        "robots": [
            {
                "id": r,
                "x_m": float(est.position_m[k, 0]),
                "y_m": float(est.position_m[k, 1]),
                "kind": "UAV" if r in uav else "UGV",
                "up": bool(up.get(r, True)),
            }
            for k, r in enumerate(ids)
        ],
        "edges": edges,
        "aligned": None
        if score is None
        else [{"id": r, "x_m": x, "y_m": y} for r, (x, y) in score.aligned_m.items()],
        "truth": None
        if score is None
        else [{"id": r, "x_m": x, "y_m": y} for r, (x, y) in score.truth_m.items()],
        "ale": None if score is None else score.ale,
        "rmse_m": None if score is None else score.rmse_m,
        "iterations": est.iterations,
        "residual_m": est.residual_m,
    }


class _Server:
    """uvicorn without its own signal handling (the service owns SIGINT/SIGTERM)."""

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


class Service:
    """Owns the session, the links, the HTTP server, the tick loop and the recording."""

    def __init__(self, config: ServiceConfig) -> None:
        self.config = config
        key = load_key(config.signing_key_file, config.signing_key_env)
        self.token = load_token(config.token, config.token_file)
        self.ingest = Ingest(IngestConfig(signing_key=key, down_after_s=config.down_after_s))
        self.session = Session(
            Localizer(config.engine()), self.ingest, None, config.iterations_per_tick
        )
        self.hub = Hub(config.ws_queue)
        self.links: list[Link] = []
        self.recorder: Recorder | None = None
        self.downlink = DownlinkEncoder() if config.downlink else None
        self.http: _Server | None = None
        self.started_ns = time.time_ns()
        self.late_ticks = 0
        self.tick_durations_s: list[float] = []
        self.session.subscribers.append(self._publish)
        self.on_tick: list[Callable[[dict[str, Any]], None]] = []

    # -- recording --------------------------------------------------------------------------
    def start_recording(self) -> Recorder:
        if self.recorder is not None:
            return self.recorder
        path = session_path(Path(self.config.record_dir), datetime.now(UTC))
        meta = {
            **self.session.metadata(),
            "service": {k: json.dumps(v) for k, v in self.config.public().items()},
        }
        self.recorder = Recorder(path, meta)
        self.session.recorder = self.recorder
        self.recorder.control(
            time.time_ns(), "start", self.session.control_config(self.session.engine.config)
        )
        log.info("recording to %s", path)
        return self.recorder

    def stop_recording(self) -> Recorder | None:
        rec, self.recorder = self.recorder, None
        self.session.recorder = None
        if rec is not None:
            rec.close()
        return rec

    # -- the loop ---------------------------------------------------------------------------
    def _on_data(self, data: bytes, link: str, peer: Hashable = None) -> None:
        self.session.on_data(data, time.time_ns(), link, peer)

    def _publish(self, est: Estimate, score: Scored | None) -> None:
        msg = tick_message(self.session, est, score, est.t_ns)
        self.hub.publish(json.dumps(msg))
        for fn in self.on_tick:
            fn(msg)
        if self.downlink is not None:
            for k, rid in enumerate(est.robot_ids):
                frame = self.downlink.encode_estimate(
                    rid, float(est.position_m[k, 0]), float(est.position_m[k, 1]), est.t_ns
                )
                for link in self.links:
                    link.send(frame)

    async def _tick_loop(self) -> None:
        loop = asyncio.get_running_loop()
        period = 1.0 / self.config.tick_hz
        deadline = loop.time()
        last_stats = 0
        while True:
            deadline += period
            delay = deadline - loop.time()
            if delay < 0:
                self.late_ticks += 1
                deadline = loop.time()
            else:
                await asyncio.sleep(delay)
            t_ns = time.time_ns()
            t0 = time.perf_counter()
            self.session.tick(t_ns)
            self.tick_durations_s.append(time.perf_counter() - t0)
            del self.tick_durations_s[:-1000]
            if self.recorder is not None and t_ns - last_stats >= self.config.stats_every_s * 1e9:
                self.recorder.stats(t_ns, self.session.stats(t_ns))
                last_stats = t_ns

    def attach(self, session: Session) -> None:
        """Serve another session (replay builds its own)."""
        self.session = session
        session.subscribers.append(self._publish)

    async def run(
        self, stop: asyncio.Event, started: asyncio.Event | None = None, live: bool = True
    ) -> None:
        """Serve until `stop` is set, then shut down cleanly. live=False: HTTP only (no links,
        no ticks, no recording): someone else drives the session (replay --serve)."""
        from dcl_gcs.app.backend import ServiceBackend

        if self.config.record and live:
            self.start_recording()
        tick_task: asyncio.Task[None] | None = None
        try:
            for url in self.config.links if live else ():
                self.links.append(await open_link(url, self._on_data))
            app = create_app(ServiceBackend(self), self.hub, self.token, self.config.protect_reads)
            self.http = _Server(app, self.config.host, self.config.port)
            await self.http.start()
            if live:
                tick_task = asyncio.create_task(self._tick_loop())
            log.info(
                "serving on http://%s:%d, links %s",
                self.config.host,
                self.http.port,
                ", ".join(self.config.links),
            )
            if started is not None:
                started.set()
            await stop.wait()
        finally:
            if tick_task is not None:
                tick_task.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await tick_task
            if self.http is not None:
                await self.http.stop()
            for link in self.links:
                await link.close()
            self.stop_recording()

    async def start(self, stop: asyncio.Event, live: bool = True) -> asyncio.Task[None]:
        """Run in a task and return it once serving; raises what made start-up fail."""
        started = asyncio.Event()
        task = asyncio.create_task(self.run(stop, started, live))
        waiter = asyncio.create_task(started.wait())
        await asyncio.wait([task, waiter], return_when=asyncio.FIRST_COMPLETED)
        if not started.is_set():
            waiter.cancel()
            task.result()  # raises the start-up error
            raise ConfigError("service stopped before it started")
        return task

    @property
    def http_port(self) -> int:
        return self.http.port if self.http is not None else 0
