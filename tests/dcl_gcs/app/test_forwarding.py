"""`--forward`: MAVProxy (a real ground station, from PyPI) receives the vehicles' traffic
through the service and relays it to a second port; a loop back into the service stops."""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from pymavlink.dialects.v20 import common

from bridges.autopilot import Fix, GeoOrigin
from bridges.forward import MapPositions, Relay
from bridges.mavlink import dialect, packer
from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.service import live_service

DCL_RANGE_ID = dialect().MAVLINK_MSG_ID_DCL_RANGE
S = 1_000_000_000


def _port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _vehicle_frames(rid: int, k: int) -> bytes:
    m = packer(rid, 1)
    m.seq = k & 0xFF
    hb = m.heartbeat_encode(10, 8, 0, 0, 4, 3).pack(m)
    m.seq = (k + 1) & 0xFF
    rng = m.dcl_range_encode(k, 1.0 + 0.001 * k, 0.01, 3 - rid, 1).pack(m)
    return hb + rng


def test_relay_drops_echoes_and_ground_station_frames():
    relay = Relay(window_ns=2 * S)
    data = _vehicle_frames(1, 0)
    assert len(relay.frames(data, 0)) == 2
    assert relay.frames(data, S) == [] and relay.echoes == 2  # back within the window
    gcs = packer(255, 190)
    assert relay.frames(gcs.heartbeat_encode(6, 8, 0, 0, 4, 3).pack(gcs), S) == []
    assert relay.not_vehicle == 1
    # the same bytes much later are the vehicle's own again (its sequence wrapped): relayed
    assert len(relay.frames(data, 300 * S)) == 2


def test_map_positions_are_global_position_int_from_the_vehicle():
    pos = MapPositions(GeoOrigin(47.0, 8.0, 400.0))
    frame = pos.frame(7, Fix(111.32, 0.0, -10.0, 0.1, 0), 2_000_000_000)
    assert frame is not None and pos.frame(300, Fix(0, 0, 0, None, 0), 0) is None
    msg = common.MAVLink(None, 1, 1).parse_buffer(frame)[0]
    assert msg.get_type() == "GLOBAL_POSITION_INT" and msg.get_srcSystem() == 7
    assert msg.lat == pytest.approx(470_010_000, abs=2) and msg.lon == 80_000_000
    assert (msg.alt, msg.relative_alt, msg.time_boot_ms) == (410_000, 10_000, 2000)


@pytest.mark.slow
def test_mavproxy_relays_the_vehicles_to_a_second_port_without_an_echo_loop(tmp_path: Path):
    gcs_in, second, svc_port = _port(), _port(), _port()
    mavproxy = Path(sys.executable).parent / "mavproxy.py"
    # MAVProxy's --out also points back at the service: a loop the relay must stop.
    proc = subprocess.Popen(
        [sys.executable, str(mavproxy), f"--master=udpin:127.0.0.1:{gcs_in}",
         f"--out=udpout:127.0.0.1:{second}", f"--out=udpout:127.0.0.1:{svc_port}",
         "--daemon", "--non-interactive", "--no-state", "--default-modules=link"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path,
        env={**os.environ, "MAVLINK20": "1"},
    )  # fmt: skip
    config = ServiceConfig(
        links=(f"udpin:127.0.0.1:{svc_port}",),
        port=0,
        record=False,
        record_dir=str(tmp_path),
        forward=(f"udpout:127.0.0.1:{gcs_in}",),
        forward_positions=True,
        origin="47.0,8.0,400",
    )
    service = live_service(config)
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", second))
    rx.setblocking(False)
    parser = dialect().MAVLink(None, 1, 1)  # the project's dialect: it knows DCL_RANGE
    parser.robust_parsing = True
    got: list[Any] = []  # pymavlink messages
    sent = 0

    def drain() -> None:
        while True:
            try:
                data = rx.recv(65536)
            except BlockingIOError:
                return
            got.extend(parser.parse_buffer(data) or [])

    async def go() -> None:
        nonlocal sent
        stop = asyncio.Event()
        task = await service.start(stop)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
            for k in range(0, 60, 2):  # 3 s: MAVProxy takes a moment to start
                for rid in (1, 2):
                    tx.sendto(_vehicle_frames(rid, k), ("127.0.0.1", svc_port))
                    sent += 2
                await asyncio.sleep(0.1)
                drain()
            await asyncio.sleep(0.5)
        drain()
        stop.set()
        await asyncio.wait_for(task, 10)

    try:
        asyncio.run(go())
    finally:
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(10) in (0, 1, -signal.SIGTERM)  # MAVProxy exits 1 on SIGTERM
        rx.close()
    vehicles = {m.get_srcSystem() for m in got if m.get_type() == "HEARTBEAT"}
    ranges = [m for m in got if m.get_msgId() == DCL_RANGE_ID]
    assert {1, 2} <= vehicles
    assert len(ranges) >= 10  # our private message ids pass MAVProxy too
    # --forward-positions: each estimate as a map position from its own vehicle id
    geo = [m for m in got if m.get_type() == "GLOBAL_POSITION_INT"]
    assert {m.get_srcSystem() for m in geo} == {1, 2}
    assert all(m.get_srcComponent() == 197 for m in geo)
    assert all(abs(m.lat - 470_000_000) < 1000 and abs(m.lon - 80_000_000) < 1000 for m in geo)
    assert service.forwarding is not None  # --forward was given
    relay = service.forwarding.relay
    assert relay.relayed <= sent  # each vehicle frame relayed at most once: no loop
    assert relay.echoes > 0  # the frames that came back through MAVProxy stopped here


@pytest.mark.slow
def test_mavsdk_discovers_the_vehicles_through_the_forward(tmp_path: Path):
    """MAVSDK (PyPI, its native library bundled) as the other ground station: it discovers
    each vehicle the service relays, by system id."""
    from mavsdk import ComponentType, Configuration, ConnectionResult, Mavsdk

    gcs_port, svc_port = _port(), _port()
    config = ServiceConfig(
        links=(f"udpin:127.0.0.1:{svc_port}",),
        port=0,
        record=False,
        record_dir=str(tmp_path),
        forward=(f"udpout:127.0.0.1:{gcs_port}",),
    )
    service = live_service(config)
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        result = mavsdk.add_any_connection(f"udpin://127.0.0.1:{gcs_port}")
        assert result == ConnectionResult.SUCCESS

        async def go() -> set[int]:
            stop = asyncio.Event()
            task = await service.start(stop)
            seen: set[int] = set()
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
                for k in range(40):
                    for rid in (4, 5, 6):
                        m = packer(rid, 1)
                        m.seq = k & 0xFF
                        hb = m.heartbeat_encode(10, 3, 0, 0, 4, 3).pack(m)  # a rover, ArduPilot
                        tx.sendto(hb, ("127.0.0.1", svc_port))
                    await asyncio.sleep(0.1)
                    seen = {s.get_system_id() for s in mavsdk.get_systems()}
                    if seen >= {4, 5, 6}:
                        break
            stop.set()
            await asyncio.wait_for(task, 10)
            return seen

        seen = asyncio.run(go())
    finally:
        mavsdk.destroy()
    assert seen >= {4, 5, 6}
