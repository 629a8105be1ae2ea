"""`dcl-gcs replay --verify` of the committed golden session (recorded as domain events,
no raw frames): bit-identical through the one driver, as a user runs it."""

from __future__ import annotations

import pytest

from cli.main import main
from tests.logs.make_golden import GOLDEN


def test_the_golden_session_verifies_from_the_cli(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["replay", str(GOLDEN), "--verify", "--no-progress"]) == 0
    assert "verify: OK, 60 estimates bit-identical" in capsys.readouterr().out
