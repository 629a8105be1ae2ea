"""The service end to end: real uvicorn on a free port, the emulator over real UDP."""

from __future__ import annotations

import base64
import json
import os
import socket
import threading
import time

import httpx
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from tests.e2e.conftest import TOKEN, LiveService, wait_for

pytestmark = pytest.mark.slow


class Reader(threading.Thread):
    """A WebSocket client that reads every message and keeps each tick number."""

    def __init__(self, url: str) -> None:
        super().__init__(daemon=True)
        self.url = url
        self.ticks: list[int] = []
        self.done = threading.Event()

    def run(self) -> None:
        with connect(self.url, open_timeout=5) as ws:
            while not self.done.is_set():
                try:
                    text = ws.recv(timeout=0.2)
                except TimeoutError:
                    continue
                except ConnectionClosed:
                    return
                msg = json.loads(text)
                assert msg["type"] == "tick"
                self.ticks.append(msg["tick"])

    def close(self) -> None:
        self.done.set()
        self.join(5)


def stalled_client(url: str) -> socket.socket:
    """A WebSocket client that completes the handshake, then never reads again (a raw
    socket with a tiny receive buffer, so the server's buffers fill within seconds)."""
    host, port = url.split("//")[1].split("/")[0].split(":")
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1024)
    sock.connect((host, int(port)))
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall(
        f"GET /api/v1/stream HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
        f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n".encode()
    )
    head = sock.recv(1024)
    assert head.startswith(b"HTTP/1.1 101"), head
    return sock


def test_fast_clients_get_every_tick_beside_a_stalled_one(live: LiveService) -> None:
    """Once the stalled client's queue overflows (kernel and transport buffers full), the
    three readers still get every tick and the engine keeps its rate."""
    hub = live.service.hub
    ws_url = live.url.replace("http", "ws") + "/api/v1/stream"
    before = len(hub.subscribers)
    slow = stalled_client(ws_url)
    readers = [Reader(ws_url) for _ in range(3)]
    for r in readers:
        r.start()
    wait_for(lambda: len(hub.subscribers) == before + 4, 5, "4 subscribers")
    wait_for(lambda: any(s.dropped > 0 for s in hub.subscribers), 20, "the stalled client to lag")
    dropped_at_start = max(s.dropped for s in hub.subscribers)
    first = live.ticks.messages[-1]["tick"] + 1
    t0 = time.monotonic()
    time.sleep(2.5)
    last = live.ticks.messages[-1]["tick"]
    elapsed_s = time.monotonic() - t0
    wait_for(lambda: all(r.ticks and r.ticks[-1] >= last for r in readers), 5, "delivery")
    published = set(range(first, last + 1))
    for r in readers:
        got = {t for t in r.ticks if first <= t <= last}
        assert got == published, f"missing ticks {sorted(published - got)[:10]}"
    dropped = max(s.dropped for s in hub.subscribers) - dropped_at_start
    for r in readers:
        r.close()
    slow.close()
    assert dropped >= len(published) - 1, "the stalled client was not stalled during the window"
    assert len(published) / elapsed_s == pytest.approx(live.config.tick_hz, rel=0.15)


def test_estimates_converge(live: LiveService) -> None:
    wait_for(lambda: live.service.session.counters.ticks >= 40, 10, "40 ticks")
    scored = [m for m in live.ticks.messages if m["ale"] is not None and len(m["robots"]) == 25]
    start_ale = scored[0]["ale"]
    recent = [m["ale"] for m in scored[-10:]]
    assert max(recent) < 0.6 * start_ale, (start_ale, recent)
    r = httpx.get(live.url + "/api/v1/metrics")
    assert r.status_code == 200
    m = r.json()
    assert m["robots"] == 25
    assert m["ale"] < 0.6 * start_ale
    assert m["counters"]["ranges"] > 1000
    est = httpx.get(live.url + "/api/v1/estimates").json()
    assert len(est["robots"]) == 25 and len(est["aligned_to_truth"]) == 25
    assert {r["kind"] for r in est["robots"]} == {"UGV", "UAV"}


def test_the_token_guards_changes_not_reads(live: LiveService) -> None:
    base = live.url + "/api/v1"
    good = {"Authorization": f"Bearer {TOKEN}"}
    for path in ("/health", "/ready", "/robots", "/graph", "/estimates", "/metrics", "/session"):
        assert httpx.get(base + path).status_code == 200, path
    assert httpx.get(live.url + "/metrics").status_code == 200
    writes = [
        ("PUT", "/engine/config", {"alpha": 0.4}),
        ("POST", "/recording/start", None),
        ("POST", "/recording/stop", None),
    ]
    for method, path, body in writes:
        for headers in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": TOKEN}):
            r = httpx.request(method, base + path, json=body, headers=headers)
            assert r.status_code == 401, (method, path, headers, r.text)
    r = httpx.put(base + "/engine/config", json={"alpha": 0.4}, headers=good)
    assert r.status_code == 200
    assert r.json()["engine"]["solver"]["alpha"] == 0.4
    assert live.service.session.engine.config.solver.alpha == 0.4
    r = httpx.put(base + "/engine/config", json={"alpha": "0.4"}, headers=good)
    assert r.status_code == 422
    r = httpx.post(base + "/recording/start", headers=good)
    assert r.status_code == 200 and r.json()["active"] is True
    r = httpx.post(base + "/recording/stop", headers=good)
    assert r.status_code == 200 and r.json()["active"] is False
