"""Shared fixtures: a Service (not serving) whose session holds real data from the emulator."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from bridges.emulator import EmulatorConfig, Swarm
from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.driver import drive
from dcl_gcs.app.session import Session
from dcl_gcs.app.sources import synthetic_events

TOKEN = "test-token"
LINK = "udpin:127.0.0.1:14550"


def feed_swarm(session: Session, robots: int = 9, duration_s: float = 1.0) -> None:
    """Drive the emulator's real MAVLink datagrams (stamped in the last seconds of wall
    time) into `session`, ticking every 100 ms of their time."""
    swarm = Swarm(EmulatorConfig(robots=robots, radius_m=0.6, noise_std_m=0.01, seed=3))
    t0 = time.time_ns() - int((duration_s + 1) * 1e9)
    drive(session, synthetic_events(swarm, duration_s, t0, link=LINK, first_tick_ns=t0))


@pytest.fixture
def fed_service(tmp_path: Path) -> Iterator[Any]:
    """A Service with a token, recordings under tmp_path, 9 robots' worth of data in it,
    localized by dcl-mds (converged within the second of data; on this sparse 9-robot graph
    some robots are `uncertain`: their std is above half of 3 range sigmas)."""
    from dcl_gcs.app.service import live_service

    cfg = ServiceConfig(
        links=(LINK,), port=0, record=False, record_dir=str(tmp_path), token=TOKEN, method="dcl-mds"
    )
    service = live_service(cfg)
    feed_swarm(service.session)
    yield service
    service.recording.stop()
