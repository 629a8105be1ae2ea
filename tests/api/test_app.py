"""The HTTP API over the real backend of a Service holding emulator data (TestClient)."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from api.app import create_app
from api.security import ApiSecurity
from tests.conftest import TOKEN

AUTH = {"Authorization": f"Bearer {TOKEN}"}


def client(service: Any, token: str | None = TOKEN, protect_reads: bool = False) -> TestClient:
    from dcl_gcs.app.backend import ServiceBackend

    security = ApiSecurity(token=token, protect_reads=protect_reads)
    app = create_app(ServiceBackend(service), service.hub, security)
    return TestClient(app, base_url="http://127.0.0.1:8000")


def test_reads_show_the_swarm(fed_service: Any) -> None:
    c = client(fed_service)
    robots = c.get("/api/v1/robots").json()
    assert [r["id"] for r in robots] == list(range(1, 10))
    assert sum(r["kind"] == "UAV" for r in robots) == 1
    assert c.get("/api/v1/robots/3").json()["id"] == 3
    r = c.get("/api/v1/robots/99")
    assert r.status_code == 404 and "99" in r.json()["detail"]
    est = c.get("/api/v1/estimates").json()
    assert len(est["robots"]) == 9 and len(est["aligned_to_truth"]) == 9
    graph = c.get("/api/v1/graph").json()
    assert graph["radius_m"] == 0.4 and len(graph["edges"]) > 9
    m = c.get("/api/v1/metrics").json()
    assert m["ticks"] == fed_service.session.counters.ticks > 5
    assert m["ale"] is not None and m["counters"]["ranges"] > 100
    text = c.get("/metrics").text
    assert "dcl_gcs_ticks_total" in text and "dcl_gcs_ale_meters" in text
    health = c.get("/api/v1/health").json()  # a folded start leaves robots not localized
    unsure = [r["id"] for r in est["robots"] if r["status"] != "localized"]
    assert health["status"] == ("degraded" if unsure else "ok")
    assert c.get("/").status_code == 200 and "app.js" in c.get("/").text


def test_ale_history_follows_the_ticks(fed_service: Any) -> None:
    points = client(fed_service).get("/api/v1/metrics/history").json()
    ticks = fed_service.session.counters.ticks
    assert 0 < len(points) <= ticks
    assert [p["t_ns"] for p in points] == sorted(p["t_ns"] for p in points)
    assert points[-1]["ale"] == fed_service.session.latest_score.ale


def test_not_ready_until_links_are_open(fed_service: Any) -> None:
    r = client(fed_service).get("/api/v1/ready")
    assert r.status_code == 503 and r.json() == {"ready": False, "reason": "links not open"}


@pytest.mark.parametrize(
    "body",
    [
        {"alpha": True},
        {"alpha": "0.5"},
        {"iterations_per_tick": 2.5},
        {"iterations_per_tick": "3"},
        {"method": 3},
        {"alpha": 5.0},
        {"radius_m": 0},
        {"unknown": 1},
        [1, 2],
        "alpha",
    ],
)
def test_wrong_types_are_422_never_500(fed_service: Any, body: Any) -> None:
    r = client(fed_service).put("/api/v1/engine/config", json=body, headers=AUTH)
    assert r.status_code == 422, r.text


def test_an_unknown_method_is_422(fed_service: Any) -> None:
    r = client(fed_service).put("/api/v1/engine/config", json={"method": "nope"}, headers=AUTH)
    assert r.status_code == 422 and "dcl-sparse" in r.text


def test_malformed_json_is_a_4xx(fed_service: Any) -> None:
    c = client(fed_service)
    for content in (b"{not json", b"\xff\xfe"):
        r = c.put(
            "/api/v1/engine/config",
            content=content,
            headers={**AUTH, "Content-Type": "application/json"},
        )
        assert r.status_code in (400, 422), (content, r.status_code)


def test_configure_changes_the_engine(fed_service: Any) -> None:
    c = client(fed_service)
    body = {"method": "central", "iterations_per_tick": 5, "radius_m": 0.5}
    r = c.put("/api/v1/engine/config", json=body, headers=AUTH)
    assert r.status_code == 200
    assert r.json()["iterations_per_tick"] == 5
    eng = fed_service.session.engine
    assert (eng.config.method, eng.config.radius_m) == ("central", 0.5)
    assert c.post("/api/v1/engine/reset", headers=AUTH).status_code == 200
    assert fed_service.session.engine.robot_ids == ()


def test_without_a_token_changes_are_403(fed_service: Any) -> None:
    c = client(fed_service, token=None)
    for method, path in (("PUT", "/api/v1/engine/config"), ("POST", "/api/v1/engine/reset")):
        r = c.request(method, path, json={}, headers=AUTH)
        assert r.status_code == 403, path
    assert c.get("/api/v1/metrics").status_code == 200


def test_protected_reads(fed_service: Any) -> None:
    c = client(fed_service, protect_reads=True)
    assert c.get("/api/v1/metrics").status_code == 401
    assert c.get("/metrics").status_code == 401
    assert c.get("/api/v1/metrics", headers=AUTH).status_code == 200
    url = "ws://127.0.0.1:8000/api/v1/stream"
    with pytest.raises(WebSocketDisconnect) as exc, c.websocket_connect(url) as ws:
        ws.receive_text()
    assert exc.value.code == 1008


def test_recording_start_stop(fed_service: Any, tmp_path: Any) -> None:
    from logs.reader import open_session

    c = client(fed_service)
    r = c.post("/api/v1/recording/start", headers=AUTH).json()
    assert r["active"] is True and r["path"].startswith(str(tmp_path))
    fed_service.session.tick(fed_service.session.latest.t_ns + 100_000_000)
    r = c.post("/api/v1/recording/stop", headers=AUTH).json()
    assert r["active"] is False and r["ok"] is True and r["messages"] > 0
    log = open_session(r["path"])
    assert log.complete


def test_the_api_offers_exactly_the_registered_methods() -> None:
    from typing import get_args

    from api.models import MethodName
    from dcl_gcs.methods import METHODS

    assert set(get_args(MethodName)) == set(METHODS)
