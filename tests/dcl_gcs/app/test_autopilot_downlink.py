"""The downlink an autopilot fuses, on real UDP sockets: one fake vehicle per socket ranges
to its neighbours and decodes, with stock pymavlink, what the service sends back."""

from __future__ import annotations

import asyncio
import socket
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pymavlink.dialects.v20 import common

from bridges.mavlink import packer
from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.service import live_service
from dcl_gcs.scenario import make_scenario
from dcl_gcs.trials import measured_graph

pytestmark = pytest.mark.slow


def _mirror(pts: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    u = (b - a) / np.linalg.norm(b - a)
    d = pts - a
    return a + 2 * np.outer(d @ u, u) - d


def _run(
    tmp_path: Path,
    seconds: float,
    anchor_ids: tuple[int, ...],
    reset_at_s: float | None = None,
    **cfg: Any,  # more ServiceConfig fields
) -> tuple[np.ndarray, dict[int, list]]:
    """Nine vehicles (3x3, 2 m square, noise 0.01 m); returns truth (9, 2) and, per vehicle
    id, the messages its own socket received."""
    sc = make_scenario("lattice", 9, side_m=2.0, radius_m=1.5, noise_std_m=0.01, emitter=None)
    g = measured_graph(sc)
    rng = np.random.default_rng(5)
    socks = {}
    for rid in range(1, 10):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        s.setblocking(False)
        socks[rid] = s
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    config = ServiceConfig(
        links=(f"udpin:127.0.0.1:{port}",),
        port=0,
        record=False,
        record_dir=str(tmp_path),
        method="central",
        radius_m=1.5,
        downlink=True,
        anchors=tuple(f"{r}:{sc.truth_m[r - 1][0]},{sc.truth_m[r - 1][1]}" for r in anchor_ids),
        **cfg,
    )
    service = live_service(config)
    mavs = {rid: packer(rid, 1) for rid in socks}
    got: dict[int, list] = {rid: [] for rid in socks}
    rx = {rid: common.MAVLink(None, 1, 1) for rid in socks}

    def send_all() -> None:
        for rid, s in socks.items():
            m = mavs[rid]
            out = [m.heartbeat_encode(10, 8, 0, 0, 4, 3).pack(m)]  # MAV_TYPE_GROUND_ROVER
            for i, j, z in zip(g.edge_i, g.edge_j, g.range_m, strict=True):
                if i + 1 == rid or j + 1 == rid:
                    other = int(j if i + 1 == rid else i) + 1
                    noisy = float(z) + float(rng.normal(0, 0.01))
                    out.append(m.dcl_range_encode(0, noisy, 0.01, other, 1).pack(m))
            s.sendto(b"".join(out), ("127.0.0.1", port))

    def drain() -> None:
        for rid, s in socks.items():
            while True:
                try:
                    data = s.recv(65536)
                except BlockingIOError:
                    break
                for msg in rx[rid].parse_buffer(data) or []:
                    got[rid].append(msg)

    async def go() -> None:
        stop = asyncio.Event()
        task = await service.start(stop)
        for k in range(int(seconds * 10)):
            if reset_at_s is not None and k == int(reset_at_s * 10):
                await asyncio.to_thread(service.submit, "reset", None, None)
            send_all()
            await asyncio.sleep(0.1)
            drain()
        stop.set()
        await asyncio.wait_for(task, 10)
        drain()

    try:
        asyncio.run(go())
    finally:
        for s in socks.values():
            s.close()
    return sc.truth_m, got


def _positions(msgs: list, kind: str) -> np.ndarray:
    return np.array([(m.x, m.y, m.z) for m in msgs if m.get_type() == kind])


def test_each_vehicle_gets_its_own_position_within_5_cm_in_the_anchored_frame(tmp_path):
    truth, got = _run(tmp_path, 3.0, (1, 9))
    mirror = _mirror(truth, truth[0], truth[8])
    err_t, err_m = [], []
    for rid, msgs in got.items():
        pos = _positions(msgs, "VISION_POSITION_ESTIMATE")
        assert len(pos) > 5, f"vehicle {rid} got {len(pos)} estimates"
        late = pos[len(pos) // 2 :]  # settled: the second half of the run
        err_t.append(np.max(np.linalg.norm(late[:, :2] - truth[rid - 1], axis=1)))
        err_m.append(np.max(np.linalg.norm(late[:, :2] - mirror[rid - 1], axis=1)))
        assert np.all(late[:, 2] == 0.0)
        assert all(m.get_srcSystem() == 255 for m in msgs)
        hb = [m for m in msgs if m.get_type() == "HEARTBEAT"]
        assert hb and hb[0].type == 6 and hb[0].autopilot == 8  # GCS, not an autopilot
        vpe = [m for m in msgs if m.get_type() == "VISION_POSITION_ESTIMATE"]
        assert vpe[-1].covariance[0] > 0 and vpe[-1].reset_counter == 0
    # Only its own: every estimate a vehicle received is within 5 cm of ITS truth (the
    # robots are 1 m apart). Two anchors leave the mirror across their line open.
    assert min(max(err_t), max(err_m)) < 0.05, (err_t, err_m)


def test_odometry_at_30_hz_with_origin_and_onboard_heartbeat(tmp_path):
    truth, got = _run(
        tmp_path,
        2.0,
        (1, 3, 7),
        downlink_message="odometry",
        downlink_hz=30.0,
        heartbeat_type="onboard",
        origin="47.0,8.0,400",
    )
    for rid, msgs in got.items():
        odo = [m for m in msgs if m.get_type() == "ODOMETRY"]
        assert odo and not any(m.get_type() == "VISION_POSITION_ESTIMATE" for m in msgs)
        late = np.array([(m.x, m.y) for m in odo[len(odo) // 2 :]])  # extrapolated ones too
        assert np.linalg.norm(late.mean(axis=0) - truth[rid - 1]) < 0.05
        last = odo[-1]
        assert last.estimator_type == 2 and last.reset_counter == 0
        hb = [m for m in msgs if m.get_type() == "HEARTBEAT"]
        assert hb and hb[0].type == 18
        origin = [m for m in msgs if m.get_type() == "SET_GPS_GLOBAL_ORIGIN"]
        assert origin and origin[0].target_system == rid
        assert (origin[0].latitude, origin[0].longitude, origin[0].altitude) == (
            470_000_000,
            80_000_000,
            400_000,
        )


def test_an_operator_reset_increments_reset_counter_on_the_wire(tmp_path):
    _truth, got = _run(tmp_path, 2.0, (1, 9), reset_at_s=1.0)
    for rid, msgs in got.items():
        counters = [m.reset_counter for m in msgs if m.get_type() == "VISION_POSITION_ESTIMATE"]
        assert counters[0] == 0 and counters[-1] == 1, (rid, counters)
        assert counters == sorted(counters)  # never back
