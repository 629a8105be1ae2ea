"""Shared by bench_service_*: the real Service beside the real emulator over loopback UDP,
with the receive time of every range report and the publish time of every tick kept."""

from __future__ import annotations

import asyncio
import socket
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from multiprocessing import get_context
from typing import Any

from bridges.emulator import EmulatorConfig, EmulatorStats, run_emulator
from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.service import Service, live_service
from dcl_gcs.events import Event, RangeReport


@dataclass
class Run:
    report_ns: list[int] = field(default_factory=list)  # receive time of each range report
    ticks: list[tuple[int, int, int]] = field(
        default_factory=list
    )  # (tick t_ns, newest, published)
    tick_wall_s: list[float] = field(default_factory=list)
    emulator: EmulatorStats | None = None
    service: Service | None = None
    reads_at: list[tuple[float, int]] = field(default_factory=list)  # (s, datagrams read)


def emulate(emu: EmulatorConfig, url: str, seconds: float) -> EmulatorStats:
    return asyncio.run(run_emulator(emu, url, asyncio.Event(), duration_s=seconds))


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def _run(emu: EmulatorConfig, seconds: float, **service_kw: Any) -> Run:
    udp = free_udp_port()
    cfg = ServiceConfig(links=(f"udpin:127.0.0.1:{udp}",), port=0, record=False, **service_kw)
    service = live_service(cfg)
    run = Run(service=service)
    session = service.session
    on_event = session.on_event

    def keep(ev: Event) -> None:
        if isinstance(ev, RangeReport):
            run.report_ns.append(ev.t_ns)
        on_event(ev)

    session.on_event = keep  # type: ignore[method-assign]

    def published(est: Any, score: Any) -> None:  # on the engine thread, after each tick
        run.ticks.append((est.t_ns, est.newest_report_ns, time.time_ns()))
        run.tick_wall_s.append(time.monotonic())

    session.subscribers.append(published)
    stop = asyncio.Event()
    task = await service.start(stop)
    t0 = time.monotonic()

    async def sample() -> None:
        while not stop.is_set():
            run.reads_at.append((time.monotonic() - t0, session.counters.frames))
            await asyncio.sleep(0.25)

    sampler = asyncio.create_task(sample())
    # the swarm is other machines: its own process, not the service's GIL
    with ProcessPoolExecutor(1, mp_context=get_context("spawn")) as pool:
        job = pool.submit(emulate, emu, f"udpout:127.0.0.1:{udp}", seconds)
        run.emulator = await asyncio.wrap_future(job)
    await asyncio.sleep(0.3)  # let the last datagrams land
    stop.set()
    await task
    await sampler
    return run


def run_service(emu: EmulatorConfig, seconds: float, **service_kw: Any) -> Run:
    return asyncio.run(_run(emu, seconds, **service_kw))
