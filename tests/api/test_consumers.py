"""Tools the project did not write accept what the API serves: Debian's `promtool check
metrics` on /metrics, `openapi-spec-validator` on /openapi.json (which declares the Bearer
scheme where the token is needed)."""

from __future__ import annotations

import os
import shutil
import subprocess
from typing import Any

import pytest
from fastapi.testclient import TestClient
from openapi_spec_validator import validate

from api.app import create_app
from api.hub import Hub
from api.security import ApiSecurity
from tests.api.fake import FakeBackend
from tests.conftest import TOKEN


def promtool() -> str:
    """The promtool binary: `make promtool` installs it when root; under CI it must be there."""
    path = shutil.which("promtool")
    if path is None:
        if os.environ.get("CI") == "true" or os.geteuid() == 0:
            pytest.fail("promtool is missing: run `make promtool` (apt package prometheus)")
        pytest.skip("promtool not installed and not root (sudo apt-get install prometheus)")
    return path


def check_metrics(text: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [promtool(), "check", "metrics"], input=text, capture_output=True, text=True, timeout=60
    )


def test_promtool_accepts_the_metrics_of_a_live_session(fed_service: Any) -> None:
    from dcl_gcs.app.backend import ServiceBackend

    app = create_app(ServiceBackend(fed_service), fed_service.hub, ApiSecurity(token=TOKEN))
    text = TestClient(app, base_url="http://127.0.0.1").get("/metrics").text
    assert "dcl_gcs_rmse_meters" in text and "dcl_gcs_residual_meters" in text
    done = check_metrics(text)
    assert done.returncode == 0, done.stdout + done.stderr


def test_promtool_accepts_every_family_of_the_fake() -> None:
    c = TestClient(create_app(FakeBackend(), Hub(), ApiSecurity()), base_url="http://127.0.0.1")
    text = c.get("/metrics").text
    for family in (
        "tick_duration_seconds",
        "skipped_ticks_total",
        "recording_ok",
        "rejected_total",
        "link_crc_errors_total",
        "link_rejected_total",
        "link_up",
    ):
        assert f"# TYPE dcl_gcs_{family} " in text
    done = check_metrics(text)
    assert done.returncode == 0, done.stdout + done.stderr


def test_promtool_refuses_an_abbreviated_unit() -> None:
    """The check is real: today's old name fails it."""
    done = check_metrics("# HELP dcl_gcs_rmse_m x\n# TYPE dcl_gcs_rmse_m gauge\ndcl_gcs_rmse_m 1\n")
    assert done.returncode != 0 and "abbreviated units" in done.stdout + done.stderr


def openapi(protect_reads: bool) -> dict[str, Any]:
    sec = ApiSecurity(token=TOKEN, protect_reads=protect_reads)
    c = TestClient(create_app(FakeBackend(), Hub(), sec), base_url="http://127.0.0.1")
    doc: dict[str, Any] = c.get("/openapi.json").json()
    return doc


@pytest.mark.parametrize("protect_reads", [False, True])
def test_openapi_is_valid_and_declares_the_bearer_scheme(protect_reads: bool) -> None:
    doc = openapi(protect_reads)
    validate(doc)
    assert doc["components"]["securitySchemes"]["HTTPBearer"]["scheme"] == "bearer"
    secured = {
        (method.upper(), path)
        for path, ops in doc["paths"].items()
        for method, op in ops.items()
        if {"HTTPBearer": []} in op.get("security", [])
    }
    writes = {
        ("PUT", "/api/v1/engine/config"),
        ("POST", "/api/v1/engine/reset"),
        ("POST", "/api/v1/recording/start"),
        ("POST", "/api/v1/recording/stop"),
        ("POST", "/api/v1/replay"),  # steering a replay: the token when there is one
    }
    reads = {("GET", p) for p in doc["paths"] if "get" in doc["paths"][p]}
    assert secured == (writes | reads if protect_reads else writes)
    assert "401" in doc["paths"]["/api/v1/engine/reset"]["post"]["responses"]
