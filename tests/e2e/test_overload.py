"""An authenticated client asks for far more work per tick than the tick has time for:
the service keeps answering, cuts the ticks short (counted), and the change can be undone.

Before the engine had its own thread, `{"method": "dcl-mds", "iterations_per_tick": 10000}`
with 100 robots froze HTTP, WebSocket, MAVLink input and SIGTERM until SIGKILL.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import httpx
import pytest

from bridges.emulator import EmulatorConfig
from tests.e2e.conftest import TOKEN, LiveService, live_config, wait_for

pytestmark = pytest.mark.slow
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture
def crowd(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveService]:
    cfg = live_config(tmp_path_factory.mktemp("rec"), method="dcl-sparse", radius_m=0.25)
    emu = EmulatorConfig(robots=100, radius_m=0.25, noise_std_m=0.01, rate_hz=5)
    svc = LiveService(cfg, emu).start()
    yield svc
    svc.stop()


def test_heaviest_accepted_tick_never_stalls_the_service(crowd: LiveService) -> None:
    url = crowd.url
    wait_for(lambda: httpx.get(url + "/api/v1/metrics").json()["robots"] >= 100, 20, "robots")
    heavy = {"method": "dcl-mds", "iterations_per_tick": 1000}
    r = httpx.put(url + "/api/v1/engine/config", json=heavy, headers=AUTH, timeout=10)
    assert r.status_code == 200, r.text
    assert r.json()["engine"]["method"] == "dcl-mds"
    too_much = {"iterations_per_tick": 10_000}
    r = httpx.put(url + "/api/v1/engine/config", json=too_much, headers=AUTH, timeout=10)
    assert r.status_code == 422  # outside the schema's bound, refused before the engine
    answered = 0
    reads_before = httpx.get(url + "/api/v1/metrics").json()["counters"]["reads"]
    for _ in range(10):
        h = httpx.get(url + "/api/v1/health", timeout=2.0)  # raises if the service froze
        assert h.status_code == 200
        answered += 1
        time.sleep(0.1)
    m = httpx.get(url + "/api/v1/metrics", timeout=2.0).json()
    assert answered == 10
    assert m["ticking"]["overrun_ticks"] > 0, m["ticking"]  # the budget cut the heavy ticks
    assert m["counters"]["reads"] > reads_before  # MAVLink input kept flowing
    light = {"method": "dcl-sparse", "iterations_per_tick": 20}
    r = httpx.put(url + "/api/v1/engine/config", json=light, headers=AUTH, timeout=10)
    assert r.status_code == 200 and r.json()["engine"]["method"] == "dcl-sparse"
    ticks = httpx.get(url + "/api/v1/metrics").json()["ticks"]
    wait_for(lambda: httpx.get(url + "/api/v1/metrics").json()["ticks"] > ticks + 5, 5, "ticks")
