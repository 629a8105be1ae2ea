"""Every route over a small fake backend: the views come out as their documented models."""

from __future__ import annotations

import time
from typing import Any

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from api.app import create_app
from api.hub import Hub
from api.security import ApiSecurity
from tests.api.fake import FakeBackend

TOKEN = "fake-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
BASE = "http://127.0.0.1:8000"
WS = "ws://127.0.0.1:8000/api/v1/stream"


def client(backend: FakeBackend | None = None, **security: Any) -> TestClient:
    sec = ApiSecurity(**{"token": TOKEN, **security})
    return TestClient(create_app(backend or FakeBackend(), Hub(), sec), base_url=BASE)


def test_reads() -> None:
    c = client()
    robots = c.get("/api/v1/robots").json()
    assert [r["id"] for r in robots] == [1, 2]
    assert robots[0]["link"]["links"]["udpin:127.0.0.1:14550"]["lost"] == 1
    assert robots[1]["link"] is None and robots[1]["status"] == "ambiguous"
    assert c.get("/api/v1/robots/2").json()["std_m"] == 0.2
    missing = c.get("/api/v1/robots/9")
    assert missing.status_code == 404 and "9" in missing.json()["detail"]
    edge = c.get("/api/v1/graph").json()["edges"][0]
    assert edge["weight"] is None and edge["outlier"] is None
    est = c.get("/api/v1/estimates").json()
    assert est["frame"] == "swarm" and est["robots"][1]["up"] is False
    assert len(est["aligned_to_truth"]) == 2 and est["ale"] == 0.0
    health = c.get("/api/v1/health").json()
    assert health["ticking"]["skipped_ticks"] == 3 and health["recording"]["active"] is False
    m = c.get("/api/v1/metrics").json()
    assert m["counters"]["ranges"] == 30 and m["ticking"]["overrun_ticks"] == 1
    assert m["rejected"]["crc"] == 1 and m["rejected"]["http_bad_host"] == 0
    assert [p["ale"] for p in c.get("/api/v1/metrics/history").json()] == [1.0, 0.5]
    assert c.get("/api/v1/session").json()["engine"]["solver"]["alpha"] == 0.5
    assert c.get("/api/v1/ready").json() == {"ready": True, "reason": "1 link(s) open, ticking"}
    assert "dcl_gcs_skipped_ticks_total 3" in c.get("/metrics").text
    schema = c.get("/api/v1/stream/schema").json()
    assert schema["title"] == "TickMessage" and "robots" in schema["required"]


def test_links_list_each_link_with_its_rejects() -> None:
    c = client()
    (link,) = c.get("/api/v1/links").json()
    assert link["name"] == "udpin:127.0.0.1:14550" and link["vehicles_up"] == 1
    assert link["crc_errors"] == 1 and link["rejected"] == {"bad_crc": 1, "nan_range": 2}
    text = c.get("/metrics").text
    assert 'dcl_gcs_link_crc_errors_total{link="udpin:127.0.0.1:14550"} 1' in text
    assert 'dcl_gcs_link_rejected_total{link="udpin:127.0.0.1:14550",kind="nan_range"} 2' in text


def test_not_ready_is_503() -> None:
    r = client(FakeBackend(ready_now=False)).get("/api/v1/ready")
    assert r.status_code == 503 and r.json()["reason"] == "links not open"


def test_control_goes_to_the_backend() -> None:
    fake = FakeBackend()
    c = client(fake)
    r = c.put(
        "/api/v1/engine/config",
        json={"method": "central", "iterations_per_tick": 3.0},
        headers=AUTH,
    )
    assert r.status_code == 200, r.text
    assert r.json()["engine"]["method"] == "central" and r.json()["iterations_per_tick"] == 3
    assert c.post("/api/v1/engine/reset", headers=AUTH).status_code == 200
    started = c.post("/api/v1/recording/start", headers=AUTH).json()
    assert started["active"] is True and started["parts"] == 1
    assert c.post("/api/v1/recording/stop", headers=AUTH).json()["active"] is False
    assert fake.calls == ["configure", "reset"]


def test_a_value_the_engine_refuses_is_400_with_its_message() -> None:
    r = client().put("/api/v1/engine/config", json={"radius_m": 500.0}, headers=AUTH)
    assert r.status_code == 400 and r.json() == {"detail": "radius too large for this fake"}


def test_changes_need_the_token_and_reads_do_not_unless_protected() -> None:
    fake = FakeBackend()
    c = client(fake)
    for headers in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": TOKEN}):
        r = c.post("/api/v1/engine/reset", headers=headers)
        assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
    assert fake.calls == []
    assert c.get("/api/v1/metrics").status_code == 200
    closed = client(token=None)
    assert closed.post("/api/v1/engine/reset", headers=AUTH).status_code == 403
    guarded = client(protect_reads=True)
    for path in ("/api/v1/health", "/api/v1/estimates", "/metrics"):
        assert guarded.get(path).status_code == 401, path
        assert guarded.get(path, headers=AUTH).status_code == 200, path


def test_the_stream_sends_what_the_hub_publishes() -> None:
    hub = Hub()
    c = TestClient(create_app(FakeBackend(), hub, ApiSecurity(token=TOKEN)), base_url=BASE)
    with c.websocket_connect(WS) as ws:
        assert len(hub.subscribers) == 1
        ws.portal.call(hub.publish, '{"type": "tick"}')  # on the app's event loop
        assert ws.receive_json() == {"type": "tick"}
        ws.close()
        deadline = time.monotonic() + 10
        while hub.subscribers and time.monotonic() < deadline:  # the client leaving is seen
            time.sleep(0.01)
        assert not hub.subscribers


def test_the_stream_in_its_lean_form() -> None:
    hub = Hub()
    c = TestClient(create_app(FakeBackend(), hub, ApiSecurity(token=TOKEN)), base_url=BASE)
    with c.websocket_connect(WS + "?format=columns") as ws:
        (sub,) = hub.subscribers
        assert sub.format == "columns"
        ws.portal.call(hub.publish, '{"type": "tick"}')  # the default form: not for this client
        ws.portal.call(hub.publish, '{"format": "columns"}', "columns")
        assert ws.receive_json() == {"format": "columns"}
        ws.close()
    with (
        pytest.raises(WebSocketDisconnect) as closed,
        c.websocket_connect(WS + "?format=xml") as ws,
    ):
        ws.receive_json()
    assert closed.value.code == 1008
    schema = c.get("/api/v1/stream/schema", params={"format": "columns"}).json()
    assert schema["title"] == "TickColumns" and "edges" in schema["required"]


def test_the_page_and_its_files() -> None:
    c = client()
    assert c.get("/").status_code == 200 and "app.js" in c.get("/").text
    assert c.get("/static/app.js").status_code == 200
