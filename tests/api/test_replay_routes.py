"""The replay routes over the fake backend: a 404 on a live service; status, play, pause,
speed and seek on a served replay; the token when the service has one."""

from __future__ import annotations

from typing import Any

from fastapi.testclient import TestClient

from api.app import create_app
from api.hub import Hub
from api.security import ApiSecurity
from api.views import ReplayStatus
from tests.api.fake import FakeBackend

TOKEN = "fake-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
BASE = "http://127.0.0.1:8000"
REPLAYING = ReplayStatus(
    playing=True,
    speed=1.0,
    position_s=2.0,
    length_s=30.0,
    seeking=False,
    finished=False,
    method="dcl-mds",
    source="s.mcap",
)


def client(backend: FakeBackend, **security: Any) -> TestClient:
    return TestClient(create_app(backend, Hub(), ApiSecurity(**security)), base_url=BASE)


def test_a_live_service_has_no_replay() -> None:
    c = client(FakeBackend(), token=TOKEN)
    assert c.get("/api/v1/replay").status_code == 404
    r = c.post("/api/v1/replay", json={"action": "pause"}, headers=AUTH)
    assert r.status_code == 404
    assert "replay --serve" in r.json()["detail"]


def test_pause_play_speed_and_seek() -> None:
    fake = FakeBackend(replaying=REPLAYING)
    c = client(fake)  # a replay served without a token: steering is open
    assert c.get("/api/v1/replay").json()["position_s"] == 2.0
    assert c.post("/api/v1/replay", json={"action": "pause"}).json()["playing"] is False
    assert c.post("/api/v1/replay", json={"action": "play"}).json()["playing"] is True
    assert c.post("/api/v1/replay", json={"action": "speed", "speed": 5}).json()["speed"] == 5
    r = c.post("/api/v1/replay", json={"action": "seek", "position_s": 12.5})
    assert r.json()["position_s"] == 12.5
    assert fake.calls == ["replay pause", "replay play", "replay speed", "replay seek"]


def test_steering_needs_the_token_when_there_is_one() -> None:
    c = client(FakeBackend(replaying=REPLAYING), token=TOKEN)
    assert c.post("/api/v1/replay", json={"action": "pause"}).status_code == 401
    assert c.post("/api/v1/replay", json={"action": "pause"}, headers=AUTH).status_code == 200
    assert c.get("/api/v1/replay").status_code == 200  # reads stay open


def test_bad_commands_are_422() -> None:
    c = client(FakeBackend(replaying=REPLAYING))
    for body in (
        {"action": "rewind"},
        {"action": "speed", "speed": 0},
        {"action": "seek", "position_s": -1},
    ):
        assert c.post("/api/v1/replay", json=body).status_code == 422, body
