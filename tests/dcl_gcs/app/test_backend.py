"""ServiceBackend: what the API sees of a Service holding emulator data."""

from __future__ import annotations

from typing import Any

import pytest

from dcl_gcs.app.backend import ServiceBackend
from dcl_gcs.errors import ConfigError


def test_views(fed_service: Any) -> None:
    b = ServiceBackend(fed_service)
    robots = b.robots()
    assert [r["id"] for r in robots] == list(range(1, 10))
    assert all(r["up"] for r in robots) and robots[0]["link"]
    h = b.health()
    assert h["status"] == "ok" and h["ticks"] == fed_service.session.counters.ticks
    assert b.ready() == (False, "links not open")
    m = b.metrics()
    assert m["robots"] == 9 and m["counters"]["reads"] == fed_service.session.counters.frames
    assert m["websocket"] == {"clients": 0, "published": 0, "dropped": 0}  # not serving
    g = b.graph()
    assert all(e["a"] < e["b"] and e["age_s"] >= 0 for e in g["edges"])
    est = b.estimates()
    assert est["tick"] == m["ticks"] and len(est["aligned_to_truth"]) == 9


def test_prometheus_text(fed_service: Any) -> None:
    text = ServiceBackend(fed_service).prometheus()
    samples = [ln for ln in text.splitlines() if ln and not ln.startswith("#")]
    values = {ln.split(" ")[0]: float(ln.split(" ")[1]) for ln in samples}
    assert values["dcl_gcs_ticks_total"] == fed_service.session.counters.ticks
    assert values["dcl_gcs_robots"] == 9


def test_configure_and_its_errors(fed_service: Any) -> None:
    b = ServiceBackend(fed_service)
    out = b.configure({"alpha": 0.3, "iterations_per_tick": 7, "method": "central"})
    assert out["iterations_per_tick"] == 7 and out["engine"]["method"] == "central"
    assert fed_service.session.engine.config.solver.alpha == 0.3
    with pytest.raises(ConfigError):
        b.configure({"iterations_per_tick": 0})
    with pytest.raises(ConfigError):
        b.configure({"radius_m": -1.0})
    with pytest.raises(ConfigError):
        b.configure({"method": "nope"})


def test_degraded_after_a_divergence(fed_service: Any) -> None:
    fed_service.session.engine.divergences = 1
    h = ServiceBackend(fed_service).health()
    assert h["status"] == "degraded" and "divergence" in h["problems"][0]


def test_recording_views(fed_service: Any) -> None:
    b = ServiceBackend(fed_service)
    assert b.stop_recording()["active"] is False
    started = b.start_recording()
    assert started["active"] is True and b.session()["recording"]["active"] is True
    stopped = b.stop_recording()
    assert stopped["path"] == started["path"] and stopped["ok"] is True
