"""Shared fixtures: a Service (not serving) whose session holds real data from the emulator."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from bridges.emulator import EmulatorConfig, Swarm
from dcl_gcs.app.config import ServiceConfig

TOKEN = "test-token"
LINK = "udpin:127.0.0.1:14550"


def feed_swarm(service: object, robots: int = 9, duration_s: float = 1.0) -> None:
    """Feed the emulator's real MAVLink datagrams (stamped in the last seconds of wall time)
    into `service.session`, ticking every 100 ms of their time."""
    session = service.session  # type: ignore[attr-defined]
    swarm = Swarm(EmulatorConfig(robots=robots, radius_m=0.6, noise_std_m=0.01, seed=3))
    t0 = time.time_ns() - int((duration_s + 1) * 1e9)
    next_tick = t0
    for dg in swarm.datagrams(duration_s, t0_ns=t0):
        while dg.t_ns >= next_tick:
            session.tick(next_tick)
            next_tick += 100_000_000
        session.on_data(dg.data, dg.t_ns, LINK)
    session.tick(next_tick)


@pytest.fixture
def fed_service(tmp_path: Path) -> Iterator[Any]:
    """A Service with a token, recordings under tmp_path, 9 robots' worth of data in it."""
    from dcl_gcs.app.service import Service

    cfg = ServiceConfig(links=(LINK,), port=0, record=False, record_dir=str(tmp_path), token=TOKEN)
    service = Service(cfg)
    feed_swarm(service)
    yield service
    service.stop_recording()
