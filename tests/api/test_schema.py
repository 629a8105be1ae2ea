"""Schemathesis over the OpenAPI document: no 5xx, no undocumented status, responses match.

The app runs over a real Service backend that holds emulator data, with the token set (reads
open, then protected); each operation is called with the right token and with none, on valid
and on invalid data.
"""

from __future__ import annotations

import itertools
from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.checks import not_a_server_error
from schemathesis.core.result import Err, Ok
from schemathesis.generation import GenerationMode

from api.app import create_app
from api.security import ApiSecurity
from tests.conftest import TOKEN


def has_inputs(op: Any) -> bool:
    return "{" in op.path or op.method.upper() in ("PUT", "PATCH")


@pytest.mark.slow
@pytest.mark.parametrize("protect_reads", [False, True])
def test_api_conforms_to_its_schema(fed_service: Any, protect_reads: bool) -> None:
    from dcl_gcs.app.backend import ServiceBackend

    # schemathesis calls the app as Host "testserver"
    security = ApiSecurity(token=TOKEN, protect_reads=protect_reads, allowed_hosts=("testserver",))
    app = create_app(ServiceBackend(fed_service), fed_service.hub, security)
    schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    results = list(schema.get_all_operations())
    assert [r.err() for r in results if isinstance(r, Err)] == []  # every operation loads
    operations = [r.ok() for r in results if isinstance(r, Ok)]
    assert len(operations) >= 13
    modes = (GenerationMode.POSITIVE, GenerationMode.NEGATIVE)
    for op, mode in itertools.product(operations, modes):
        if mode is GenerationMode.NEGATIVE and not has_inputs(op):
            continue  # nothing to get wrong

        @given(case=op.as_strategy(mode))
        @settings(
            max_examples=30,
            deadline=None,
            derandomize=True,
            database=None,
            suppress_health_check=list(HealthCheck),
        )
        def check(case: Any) -> None:
            # /ready answers a documented 503 here (the service never opened its links)
            skip = [not_a_server_error] if case.path == "/api/v1/ready" else []
            for headers in ({"Authorization": f"Bearer {TOKEN}"}, {}):
                case.call_and_validate(headers=headers, excluded_checks=skip)

        check()
