"""The composition root of a running service: the parts, assembled, and their lifetime.

    service = live_service(config)        # links -> inbox -> engine thread -> hub, recording
    await service.run(stop)               # until `stop` is set; then everything closed

A `Service` is only its parts (`session`, `ticker`, `recording`, `links`, `hub`) and the
order in which they start and stop; the API reads them through `ServiceBackend`.
`replay --serve` assembles the same parts around a recording instead of links.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import logging
import sys
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from threadpoolctl import threadpool_limits

from api.app import create_app
from api.auth import load_token
from api.hub import Hub
from api.security import ApiSecurity, default_allowed_hosts
from api.server import HttpServer
from bridges.autopilot_stream import AutopilotStream
from bridges.forwarding import Forwarding
from bridges.ingest import Ingest, IngestConfig
from bridges.links import Peer
from bridges.signing import load_key
from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.consumers import autopilot_stream, forwarding, foxglove_live
from dcl_gcs.app.engine_thread import EngineThread, LiveClock, new_inbox
from dcl_gcs.app.live_links import LiveLinks
from dcl_gcs.app.publish import Publisher
from dcl_gcs.app.recording import Recording
from dcl_gcs.app.session import Session
from dcl_gcs.engine import EngineConfig, Localizer
from dcl_gcs.events import Control
from dcl_gcs.fused_step import warm_up_kernel

if TYPE_CHECKING:
    from dcl_gcs.app.backend import ReplayPart
    from logs.foxglove_live import FoxgloveLive

log = logging.getLogger(__name__)

STOP_TIMEOUT_S = 2.0
CONTROL_TIMEOUT_S = 5.0


def api_security(config: ServiceConfig, token: str | None) -> ApiSecurity:
    return ApiSecurity(
        token=token,
        protect_reads=config.reads_need_token,
        allowed_hosts=config.allowed_hosts or default_allowed_hosts(config.host),
        allowed_origins=config.allowed_origins,
        max_body_bytes=config.max_body_kb * 1024,
    )


@dataclass
class Service:
    config: ServiceConfig
    session: Session
    ticker: EngineThread
    recording: Recording
    links: LiveLinks
    hub: Hub
    token: str | None = None
    started_ns: int = field(default_factory=time.time_ns)
    http: HttpServer | None = None
    publisher: Publisher | None = None
    autopilot: AutopilotStream | None = None
    forwarding: Forwarding | None = None
    foxglove: FoxgloveLive | None = None
    replay: ReplayPart | None = None  # a served replay's controls (replay --serve)

    def submit(
        self, action: str, config: EngineConfig | None, iterations_per_tick: int | None
    ) -> None:
        """Run an operator's control on the engine thread; returns once it ran (its error
        raised here), or after CONTROL_TIMEOUT_S with the change still queued."""
        settings = self.session.control_config(config) if config is not None else {}
        if iterations_per_tick is not None:
            settings["iterations_per_tick"] = iterations_per_tick
        ev = Control(time.time_ns(), action, settings)
        fut = self.ticker.call(lambda: self.session.control(ev))
        with contextlib.suppress(TimeoutError):
            fut.result(CONTROL_TIMEOUT_S)

    @property
    def http_port(self) -> int:
        return self.http.port if self.http is not None else 0

    async def run(self, stop: asyncio.Event, started: asyncio.Event | None = None) -> None:
        """Serve until `stop` is set, then shut down: engine stopped (within a bound),
        links closed, recording finished."""
        from dcl_gcs.app.backend import ServiceBackend

        loop = asyncio.get_running_loop()
        self.autopilot = autopilot_stream(self.config, self.session, self.links.send_to, loop)
        self.forwarding = forwarding(self.config, self.session, loop)
        self.publisher = Publisher(
            self.session,
            self.hub,
            loop,
            stats_every_s=self.config.stats_every_s,
            autopilot=self.autopilot,
            frame_from_uav=self.config.frame_from_uav,
        )
        tasks: list[asyncio.Task[None]] = []
        try:
            if self.config.record:
                self.recording.start()
            await self.links.open()
            if self.forwarding is not None:
                await self.forwarding.open()
                self.session.taps.append(self.forwarding.tap)
            if self.autopilot is not None:
                tasks.append(self.autopilot.start())
            if self.config.foxglove_port >= 0:
                self.foxglove = foxglove_live(self.config, self.session)
            app = create_app(
                ServiceBackend(self, self.replay), self.hub, api_security(self.config, self.token)
            )
            self.http = HttpServer(app, self.config.host, self.config.port)
            await self.http.start()
            settle_process()
            self.ticker.start()
            log.info("serving on http://%s:%d", self.config.host, self.http.port)
            if started is not None:
                started.set()
            while not (stop.is_set() or self.ticker.done.is_set()):
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(stop.wait(), 0.5)
        finally:
            for task in tasks:
                await AutopilotStream.stop(task)
            self.ticker.stop(STOP_TIMEOUT_S)
            if self.foxglove is not None:
                self.foxglove.close()
            if self.http is not None:
                await self.http.stop()
            await self.links.close()
            if self.forwarding is not None:
                await self.forwarding.close()
            self.recording.stop(timeout_s=STOP_TIMEOUT_S)
        if self.ticker.error is not None:
            raise self.ticker.error

    async def start(self, stop: asyncio.Event) -> asyncio.Task[None]:
        """Run in a task and return it once serving; raises what made start-up fail."""
        started = asyncio.Event()
        task = asyncio.create_task(self.run(stop, started))
        waiter = asyncio.create_task(started.wait())
        await asyncio.wait([task, waiter], return_when=asyncio.FIRST_COMPLETED)
        if not started.is_set():
            waiter.cancel()
            task.result()  # raises the start-up error
        return task


def settle_process() -> None:
    """Tune the process for steady ticks:
    - keep what start-up built out of every later collection, and collect the young
      generation less often (full collections over the service's long-lived objects took
      about 90 ms every second at 200 robots, each one a late tick);
    - one BLAS thread (see cli.main; for services started in-process);
    - hand the GIL over every 1 ms, so the event loop is not kept waiting behind the engine."""
    threadpool_limits(1, user_api="blas")
    gc.collect()
    gc.freeze()
    gc.set_threshold(50_000, 20, 100)
    sys.setswitchinterval(0.001)


def assemble(
    config: ServiceConfig, session: Session, ticker: EngineThread, links: LiveLinks
) -> Service:
    """The parts every service has around a session and what drives it."""
    token = load_token(config.token, config.token_file)
    config.check_exposure(token)
    return Service(
        config=config,
        session=session,
        ticker=ticker,
        recording=Recording(
            session,
            ticker,
            config.record_dir,
            config.public(),
            config.recording_policy(),
            config.frame_spec() if config.anchors else None,
        ),
        links=links,
        hub=Hub(config.ws_queue),
        token=token,
    )


def live_session(config: ServiceConfig) -> Session:
    key = load_key(config.signing_key_file, config.signing_key_env)
    ingest = Ingest(IngestConfig(signing_key=key, down_after_s=config.down_after_s))
    return Session(Localizer(config.engine()), ingest, None, config.iterations_per_tick)


def live_service(config: ServiceConfig) -> Service:
    """Links in, the engine on its own thread ticking at config.tick_hz."""
    warm_up_kernel()  # its compilation (or its cache's load) is not the first tick's
    session = live_session(config)
    ingest = session.ingest
    assert isinstance(ingest, Ingest)  # live_session built it
    inbox = new_inbox()
    clock = LiveClock(inbox, config.tick_hz)
    ticker = EngineThread(session, clock)

    def closed(link: str, peer: Peer) -> None:  # a TCP client left: free its stream tail
        ticker.call(lambda: ingest.forget(link, peer))

    return assemble(config, session, ticker, LiveLinks(config.links, inbox, closed))
