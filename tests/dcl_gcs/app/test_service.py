"""Service: the tick message, start/stop on real sockets, recording to a readable MCAP."""

from __future__ import annotations

import asyncio
import socket
from pathlib import Path
from typing import Any

import httpx
import pytest
from mcap.reader import make_reader

from bridges.emulator import EmulatorConfig, Swarm
from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.service import live_service
from dcl_gcs.errors import ConfigError
from tests.e2e.conftest import free_udp_port


def test_serves_reads_udp_and_stops(tmp_path: Path) -> None:
    port = free_udp_port()
    cfg = ServiceConfig(
        links=(f"udpin:127.0.0.1:{port}",), port=0, record=True, record_dir=str(tmp_path)
    )
    service = live_service(cfg)
    got: list[dict[str, Any]] = []
    service.session.subscribers.append(lambda est, score: got.append({"tick": est.tick}))
    swarm = Swarm(EmulatorConfig(robots=9, radius_m=0.6))
    datagrams = [dg.data for dg in swarm.datagrams(0.3)]

    async def go() -> dict[str, Any]:
        stop = asyncio.Event()
        task = await service.start(stop)
        assert service.http_port > 0
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
            for data in datagrams:
                tx.sendto(data, ("127.0.0.1", port))
        await asyncio.sleep(0.4)
        async with httpx.AsyncClient() as c:
            r = await c.get(f"http://127.0.0.1:{service.http_port}/api/v1/ready")
        stop.set()
        await asyncio.wait_for(task, 10)
        return dict(r.json())

    ready = asyncio.run(go())
    assert ready["ready"] is True
    assert service.session.counters.frames == len(datagrams)
    assert len(service.session.engine.robot_ids) == 9
    assert [m["tick"] for m in got] == list(range(1, service.session.counters.ticks + 1))
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as again:
        again.bind(("127.0.0.1", port))  # the link was closed
    files = list(tmp_path.glob("*.mcap"))
    assert len(files) == 1
    with files[0].open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        topics = {ch.topic for ch in summary.channels.values()}
        count = sum(1 for _ in reader.iter_messages())
    assert count > len(datagrams) and len(topics) >= 3


def test_a_taken_http_port_fails_start_with_a_config_error(tmp_path: Path) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        cfg = ServiceConfig(
            links=(f"udpin:127.0.0.1:{free_udp_port()}",),
            port=taken.getsockname()[1],
            record=False,
            record_dir=str(tmp_path),
        )

        async def go() -> None:
            await live_service(cfg).start(asyncio.Event())

        with pytest.raises(ConfigError, match="cannot listen"):
            asyncio.run(go())


def test_recording_start_is_idempotent_and_stop_finishes(fed_service: Any) -> None:
    rec = fed_service.recording
    path = rec.start().path
    assert path is not None and rec.start().path == path and rec.status().active
    fed_service.session.tick(fed_service.session.latest.t_ns + 100_000_000)
    stopped = rec.stop()
    assert stopped.path == path and not stopped.active
    assert not rec.status().active and rec.stop().path == path
    with Path(path).open("rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) > 0
