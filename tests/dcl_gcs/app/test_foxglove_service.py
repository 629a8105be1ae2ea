"""`serve --foxglove-port`: a real Foxglove-protocol client connected to the running
service (emulated swarm on a real UDP link) receives live /scene messages."""

from __future__ import annotations

import asyncio
import json
import socket
import struct
from pathlib import Path

import pytest
import websockets
from websockets.typing import Subprotocol

from bridges.emulator import EmulatorConfig, Swarm
from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.service import live_service
from logs import schemas as s

pytestmark = pytest.mark.slow


def _port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def test_a_foxglove_client_receives_the_live_service_scene(tmp_path: Path) -> None:
    port = _port()
    cfg = ServiceConfig(
        links=(f"udpin:127.0.0.1:{port}",),
        port=0,
        record=False,
        record_dir=str(tmp_path),
        foxglove_port=0,
        radius_m=0.6,
    )
    service = live_service(cfg)
    datagrams = [dg.data for dg in Swarm(EmulatorConfig(robots=9, radius_m=0.6)).datagrams(1.0)]

    async def go() -> bytes:
        stop = asyncio.Event()
        task = await service.start(stop)
        try:
            assert service.foxglove is not None
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
                for data in datagrams:
                    tx.sendto(data, ("127.0.0.1", port))
            uri = f"ws://127.0.0.1:{service.foxglove.port}"
            async with websockets.connect(uri, subprotocols=[Subprotocol("foxglove.sdk.v1")]) as ws:
                channels: dict[str, dict] = {}
                while s.SCENE not in channels:
                    msg = json.loads(await asyncio.wait_for(ws.recv(), 10))
                    if msg["op"] == "advertise":
                        channels.update({c["topic"]: c for c in msg["channels"]})
                sub = {"id": 3, "channelId": channels[s.SCENE]["id"]}
                await ws.send(json.dumps({"op": "subscribe", "subscriptions": [sub]}))
                for _ in range(100):  # the engine ticks at 10 Hz: a scene soon after
                    with tx_again() as tx:
                        for data in datagrams[:20]:
                            tx.sendto(data, ("127.0.0.1", port))
                    try:
                        frame = await asyncio.wait_for(ws.recv(), 0.2)
                    except TimeoutError:
                        continue
                    if isinstance(frame, bytes) and frame[0] == 0x01:
                        return frame
                raise AssertionError("no live /scene message")
        finally:
            stop.set()
            await asyncio.wait_for(task, 10)

    frame = asyncio.run(go())
    sub_id, _t = struct.unpack_from("<IQ", frame, 1)
    assert sub_id == 3
    entities = {e["id"]: e for e in json.loads(frame[13:])["entities"]}
    assert "robots" in entities and len(entities["robots"]["spheres"]) >= 3


def tx_again() -> socket.socket:
    return socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
