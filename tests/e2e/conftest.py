"""A live service (real uvicorn, real UDP) beside the emulator, run in a background thread."""

from __future__ import annotations

import asyncio
import json
import socket
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import pytest

from api.views import TickMessage
from bridges.emulator import EmulatorConfig, EmulatorStats, run_emulator
from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.service import live_service

TOKEN = "e2e-token"


def free_udp_port() -> int:
    """A UDP port nobody holds right now (bind to port 0, read it, release it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for(cond: Callable[[], bool], timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.02)


@dataclass
class TickLog:
    """Every tick message the service published (appended on the service's loop)."""

    messages: list[dict[str, Any]] = field(default_factory=list)
    wall_s: list[float] = field(default_factory=list)

    def __call__(self, msg: TickMessage) -> None:
        self.messages.append(json.loads(msg.to_json()))  # as a WebSocket client gets it
        self.wall_s.append(time.monotonic())


class LiveService:
    """`Service` + `run_emulator` on their own event loop in a thread; `stop()` ends both."""

    def __init__(self, config: ServiceConfig, emulator: EmulatorConfig | None) -> None:
        self.config = config
        self.emulator = emulator
        self.service = live_service(config)
        self.ticks = TickLog()
        self.emulator_stats: EmulatorStats | None = None
        self.error: BaseException | None = None
        self._ready = threading.Event()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._thread = threading.Thread(target=self._main, daemon=True)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.service.http_port}"

    def start(self) -> LiveService:
        self._thread.start()
        if not self._ready.wait(10) or self.error is not None:
            raise AssertionError(f"service did not start: {self.error!r}")
        return self

    def stop(self) -> None:
        if self._loop is not None and self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(10)
        assert not self._thread.is_alive(), "service did not stop within 10 s"
        if self.error is not None:
            raise self.error

    def _main(self) -> None:
        try:
            asyncio.run(self._run())
        except BaseException as exc:  # surfaced by start()/stop() in the test's thread
            self.error = exc
            self._ready.set()

    async def _run(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        task = await self.service.start(self._stop)
        assert self.service.publisher is not None
        self.service.publisher.on_tick.append(self.ticks)
        emu = None
        if self.emulator is not None:
            link = self.config.links[0].replace("udpin:", "udpout:")
            emu = asyncio.create_task(run_emulator(self.emulator, link, self._stop))
        self._ready.set()
        await task
        if emu is not None:
            self.emulator_stats = await emu


def live_config(tmp: Any, **kw: Any) -> ServiceConfig:
    base: dict[str, Any] = {
        "links": (f"udpin:127.0.0.1:{free_udp_port()}",),
        "port": 0,
        "record": False,
        "record_dir": str(tmp),
        "token": TOKEN,
    }
    base.update(kw)
    return ServiceConfig(**base)


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveService]:
    """One service fed by the 25-robot lattice + UAV (noise 0.01 m), shared by a module."""
    cfg = live_config(tmp_path_factory.mktemp("rec"))
    svc = LiveService(cfg, EmulatorConfig(robots=25, radius_m=0.4, noise_std_m=0.01)).start()
    yield svc
    svc.stop()
