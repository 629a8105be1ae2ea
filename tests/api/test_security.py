"""The web side holds: Host allow-list (DNS rebinding), WebSocket Origin, body limits, NaN,
tokens. Over the fake backend, with FastAPI's TestClient and a real uvicorn server."""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
import uvicorn
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from api.app import create_app
from api.hub import Hub
from api.routes.deps import state_of
from api.security import ApiSecurity, split_host
from dcl_gcs.errors import ConfigError
from tests.api.fake import FakeBackend

TOKEN = "fake-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
WS = "ws://127.0.0.1:8000/api/v1/stream"


def client(**security: Any) -> TestClient:
    sec = ApiSecurity(**{"token": TOKEN, **security})
    return TestClient(create_app(FakeBackend(), Hub(), sec), base_url="http://127.0.0.1:8000")


# -- the settings -------------------------------------------------------------------------------
def test_host_matching() -> None:
    sec = ApiSecurity()
    for host in ("127.0.0.1", "127.0.0.1:8000", "LOCALHOST:1", "[::1]:8000", "[::1]"):
        assert sec.host_allowed(host), host
    for host in ("evil.example", "evil.example:8000", "127.0.0.2", "", "localhost:x", "[::1"):
        assert not sec.host_allowed(host), host
    lan = ApiSecurity(allowed_hosts=("gcs.lan:8000", "*.swarm.test"))
    assert lan.host_allowed("gcs.lan:8000") and not lan.host_allowed("gcs.lan:9000")
    assert lan.host_allowed("a.swarm.test:1") and not lan.host_allowed("swarmXtest")
    assert ApiSecurity(allowed_hosts=("*",)).host_allowed("anything:1")
    assert split_host("[::1]:8000") == ("[::1]", 8000) and split_host("h") == ("h", None)


def test_origin_matching() -> None:
    sec = ApiSecurity()
    assert sec.origin_allowed(None, "127.0.0.1:8000")
    assert sec.origin_allowed("http://127.0.0.1:8000", "127.0.0.1:8000")
    assert not sec.origin_allowed("http://evil.example", "127.0.0.1:8000")
    assert not sec.origin_allowed("http://127.0.0.1:9999", "127.0.0.1:8000")
    assert not sec.origin_allowed("null", "127.0.0.1:8000")
    # rebinding: same origin as Host, but the Host is not ours
    assert not sec.origin_allowed("http://evil.example:8000", "evil.example:8000")
    listed = ApiSecurity(allowed_origins=("https://console.lan",))
    assert listed.origin_allowed("https://console.lan/", "127.0.0.1:8000")
    assert ApiSecurity(allowed_origins=("*",)).origin_allowed("http://x", "127.0.0.1:1")


def test_settings_that_make_no_sense_are_config_errors() -> None:
    with pytest.raises(ConfigError, match="need an API token"):
        ApiSecurity(protect_reads=True)
    with pytest.raises(ConfigError, match="body limit"):
        ApiSecurity(max_body_bytes=0)
    with pytest.raises(ConfigError, match="allowed hosts"):
        ApiSecurity(allowed_hosts=())


# -- REST ---------------------------------------------------------------------------------------
def test_dns_rebinding_host_is_400() -> None:
    c = client()
    r = c.get("/api/v1/estimates", headers={"Host": "evil.example"})
    assert r.status_code == 400 and "Host" in r.json()["detail"]
    assert c.get("/api/v1/estimates", headers={"Host": "localhost:8000"}).status_code == 200
    assert c.get("/api/v1/metrics").json()["rejected"]["http_bad_host"] == 1
    opted_out = client(allowed_hosts=("*",))
    assert opted_out.get("/api/v1/health", headers={"Host": "evil.example"}).status_code == 200


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
def test_nan_in_a_body_is_422_without_echo(literal: str) -> None:
    body = f'{{"alpha": {literal}, "radius_m": {literal}}}'
    r = client().put(
        "/api/v1/engine/config",
        content=body,
        headers={**AUTH, "Content-Type": "application/json"},
    )
    assert r.status_code == 422, r.text
    problems = r.json()["detail"]
    assert {tuple(p["loc"]) for p in problems} == {("body", "alpha"), ("body", "radius_m")}
    assert all(set(p) == {"loc", "msg", "type"} for p in problems)
    assert all(p["msg"] == "Input should be a finite number" for p in problems)
    assert "nan" not in r.text.lower() and "infinity" not in r.text.lower()


def test_a_422_never_echoes_the_input() -> None:
    marker = "ECHO" * 1000
    r = client().put("/api/v1/engine/config", json={"method": marker}, headers=AUTH)
    assert r.status_code == 422 and marker[:20] not in r.text and "dcl-sparse" in r.text


def test_a_body_over_the_limit_is_413_at_once() -> None:
    c = client(max_body_bytes=1024)
    r = c.put("/api/v1/engine/config", content=b"x" * 2000, headers=AUTH)
    assert r.status_code == 413 and "1024" in r.json()["detail"] and "xxx" not in r.text

    def chunks() -> Iterator[bytes]:  # no Content-Length: chunked transfer
        for _ in range(10):
            yield b" " * 500

    r = c.put("/api/v1/engine/config", content=chunks(), headers=AUTH)
    assert r.status_code == 413, r.text
    assert c.get("/api/v1/metrics").json()["rejected"]["http_body_too_large"] == 2
    ok = c.put("/api/v1/engine/config", json={"alpha": 0.4}, headers=AUTH)
    assert ok.status_code == 200


# -- WebSocket ----------------------------------------------------------------------------------
def refused_code(c: TestClient, url: str = WS, **headers: str) -> int | None:
    """The close code of a refused handshake, or None once accepted (the client then
    leaves, and the server is seen to let its subscriber go)."""
    hub = state_of(c.app).hub
    try:
        with c.websocket_connect(url, headers=headers) as ws:
            ws.close()
            deadline = time.monotonic() + 10
            while hub.subscribers and time.monotonic() < deadline:
                time.sleep(0.01)
            assert not hub.subscribers
            return None
    except WebSocketDisconnect as exc:
        return exc.code


def test_websocket_origin() -> None:
    c = client()
    assert refused_code(c) is None  # no Origin: not a browser
    assert refused_code(c, origin="http://127.0.0.1:8000") is None
    assert refused_code(c, origin="http://evil.example") == 1008
    assert refused_code(c, url="ws://evil.example:8000/api/v1/stream") == 1008
    assert c.get("/api/v1/metrics").json()["rejected"]["http_bad_origin"] == 1
    listed = client(allowed_origins=("https://console.lan",))
    assert refused_code(listed, origin="https://console.lan") is None


def test_websocket_token_with_protected_reads() -> None:
    c = client(protect_reads=True)
    assert refused_code(c) == 1008
    assert refused_code(c, url=WS + "?token=wrong") == 1008
    assert refused_code(c, url=WS + f"?token={TOKEN}") is None
    assert refused_code(c, authorization=f"Bearer {TOKEN}") is None


# -- a real server --------------------------------------------------------------------------------
@pytest.fixture
def server() -> Iterator[str]:
    app = create_app(FakeBackend(), Hub(), ApiSecurity(token=TOKEN))
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    srv = uvicorn.Server(uvicorn.Config(app, log_level="warning", ws="websockets-sansio"))
    thread = threading.Thread(target=srv.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    while not srv.started:
        time.sleep(0.01)
    yield f"127.0.0.1:{port}"
    srv.should_exit = True
    thread.join(5)


def test_a_real_server_refuses_a_50_mb_body_without_reading_it(server: str) -> None:
    big = b"[" + b"1," * (25 * 1024 * 1024) + b"1]"
    r = httpx.put(f"http://{server}/api/v1/engine/config", content=big, headers=AUTH, timeout=30)
    assert r.status_code == 413 and len(r.content) < 200


def test_a_real_server_checks_host_and_origin(server: str) -> None:
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect
    from websockets.typing import Origin

    r = httpx.get(f"http://{server}/api/v1/health", headers={"Host": "evil.example"})
    assert r.status_code == 400
    with connect(f"ws://{server}/api/v1/stream") as ws:
        ws.ping().wait(5)
    evil = Origin("http://evil.example")
    with (
        pytest.raises(InvalidStatus) as refused,
        connect(f"ws://{server}/api/v1/stream", origin=evil),
    ):
        pass
    assert refused.value.response.status_code == 403  # a close before accept, over HTTP
    rejected = json.loads(httpx.get(f"http://{server}/api/v1/metrics").text)["rejected"]
    assert rejected["http_bad_origin"] == 1


def test_loopback_bind_addresses() -> None:
    from api.security import is_loopback

    for host in ("127.0.0.1", "127.1.2.3", "::1", "[::1]", "localhost"):
        assert is_loopback(host), host
    for host in ("0.0.0.0", "::", "192.168.1.5", "gcs.lan"):
        assert not is_loopback(host), host


def test_default_hosts_follow_the_bind_address() -> None:
    from api.security import LOOPBACK_HOSTS, default_allowed_hosts

    for bind in ("127.0.0.1", "0.0.0.0", "::", "localhost"):
        assert default_allowed_hosts(bind) == LOOPBACK_HOSTS, bind
    assert default_allowed_hosts("192.168.1.5")[-1] == "192.168.1.5"
    assert default_allowed_hosts("fd00::5")[-1] == "[fd00::5]"
    assert default_allowed_hosts("gcs.lan")[-1] == "gcs.lan"
    assert ApiSecurity(allowed_hosts=default_allowed_hosts("fd00::5")).host_allowed("[fd00::5]:80")
