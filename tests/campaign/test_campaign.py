"""The reliability campaign: every case runs at tiny sizes and holds; the table renders."""

from __future__ import annotations

import pytest

from campaign import cases, run_campaign
from campaign.report import Row, render_report, row
from campaign.sizes import TINY
from dcl_gcs.app.main import main
from dcl_gcs.errors import ConfigError


def test_the_table_has_one_row_per_case_with_its_command() -> None:
    ok = row("fuzz", "bad_input", "did a|b", "1 datagram", "nothing", [], {}, long=False)
    bad = row("soak", "load", "ran", "1 min", "2 frames", ["read 1 of 3"], {}, long=True)
    text = render_report([ok, bad], long=False, wall_s=3.0)
    lines = [ln for ln in text.splitlines() if ln.startswith("| ")]
    assert len(lines) == 3  # header + 2 rows
    assert "did a\\|b" in lines[1] and "`dcl-gcs campaign --only fuzz`" in lines[1]
    assert "FAIL: read 1 of 3" in lines[2] and "--only soak --long" in lines[2]


def test_an_unknown_case_is_a_clear_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ConfigError, match="unknown case"):
        run_campaign(TINY, ["nope"])
    assert main(["campaign", "--only", "nope"]) == 2
    assert capsys.readouterr().err.startswith("dcl-gcs campaign: error: unknown case")


@pytest.mark.slow
def test_every_case_runs_tiny_and_holds() -> None:
    rows: list[Row] = run_campaign(TINY)
    assert [r.case for r in rows] == list(cases())
    for r in rows:
        assert r.ok, (r.case, r.checks)
    assert {r.case: r for r in rows}["bad_files"].figures["cases"] >= 20
    by = {r.case: r for r in rows}
    assert by["soak"].figures["read"] == by["soak"].figures["sent"] > 0
    assert by["fuzz"].figures["valid_ranges_lost"] == 0
    assert by["signing_flood"].figures["estimates_identical"]
