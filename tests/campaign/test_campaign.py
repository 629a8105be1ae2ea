"""The reliability campaign: every case runs at tiny sizes and holds; the table renders; a
case that cannot measure or crashes is a failed row, not the end of the campaign."""

from __future__ import annotations

import pytest

from campaign import cases, run_campaign
from campaign.errors import need
from campaign.registry import Case
from campaign.report import Row, render_report, row
from campaign.sizes import TINY, Sizes
from cli.main import main
from dcl_gcs.errors import ConfigError


def test_the_table_has_one_row_per_case_with_its_command() -> None:
    ok = row("fuzz", "bad_input", "did a|b", "1 datagram", "nothing", [], {}, long=False)
    bad = row("soak", "load", "ran", "1 min", "2 frames", ["read 1 of 3"], {}, long=True)
    text = render_report([ok, bad], long=False, wall_s=3.0)
    lines = [ln for ln in text.splitlines() if ln.startswith("| ")]
    assert len(lines) == 3  # header + 2 rows
    assert "did a\\|b" in lines[1] and "`python -m campaign --only fuzz`" in lines[1]
    assert "FAIL: read 1 of 3" in lines[2] and "--only soak --long" in lines[2]


def test_an_unknown_case_is_a_clear_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ConfigError, match="unknown case"):
        run_campaign(TINY, ["nope"])
    assert main(["campaign", "--only", "nope"]) == 2
    assert capsys.readouterr().err.startswith("dcl-gcs campaign: error: unknown case")


def test_a_case_that_cannot_measure_or_crashes_is_a_failed_row(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def cannot(sizes: Sizes) -> Row:
        return need(None, "the service started without a recorder")

    def crashes(sizes: Sizes) -> Row:
        raise RuntimeError("boom")

    fake = {"cannot": Case("faults", cannot), "crashes": Case("load", crashes)}
    monkeypatch.setattr("campaign.cases", lambda: fake)
    cannot_row, crash_row = run_campaign(TINY)
    assert not cannot_row.ok and cannot_row.group == "faults"
    assert cannot_row.checks == ("the service started without a recorder",)
    assert cannot_row.done == "could not run"
    assert not crash_row.ok and crash_row.checks == ("RuntimeError: boom",)
    assert crash_row.command == "python -m campaign --only crashes"


# Cases that measure a defect still open, with where it is tracked: they must run and
# report their figures; they are not yet required to hold.
OPEN_DEFECTS: dict[str, str] = {}


@pytest.mark.slow
def test_every_case_runs_tiny_and_holds() -> None:
    rows: list[Row] = run_campaign(TINY)
    assert [r.case for r in rows] == list(cases())
    for r in rows:
        if r.case in OPEN_DEFECTS:
            assert r.done != "could not run" and r.figures, (r.case, r.checks)
            continue
        assert r.ok, (r.case, r.checks)
    assert {r.case: r for r in rows}["bad_files"].figures["cases"] >= 20
    by = {r.case: r for r in rows}
    assert by["soak"].figures["read"] == by["soak"].figures["sent"] > 0
    assert by["soak"].figures["tick_late_p99_ms"] >= 0  # timing measured, not judged at TINY
    assert by["fuzz"].figures["valid_ranges_lost"] == 0
    assert by["signing_flood"].figures["estimates_identical"]
    # the attack cases (issue 11): what each must show, at tiny sizes
    assert by["reflector"].figures["junk_datagrams_back"] == 0
    assert by["reflector"].figures["misrouted"] == 0
    assert by["overrun"].figures["too_much_status"] == 422
    assert by["overrun"].figures["exit_code"] == 0
    assert by["tcpin_clients"].figures["ranges_in"] == by["tcpin_clients"].figures["frames_sent"]
    assert by["scanner_flood"].figures["vehicle_loss_pct"] < 1.0
    assert by["junk_disk"].figures["extra_mb_per_10_min"] < 1.0
    peaks = by["mcap_bombs"].figures["peak_mb"]
    assert len(peaks) == 4 and max(v for p in peaks.values() for v in p.values()) < 200


def test_the_kernels_receive_drops_are_read_per_socket() -> None:
    """What the reflector case forgives: drops the kernel counted at a full socket."""
    import socket

    from campaign.attack_peers import udp_receive_drops

    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 2048)
    rx.bind(("127.0.0.1", 0))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    port = rx.getsockname()[1]
    try:
        assert udp_receive_drops({port}) == {port: 0}
        for _ in range(200):  # never read: the buffer fills, the kernel drops the rest
            tx.sendto(b"x" * 100, ("127.0.0.1", port))
        assert udp_receive_drops({port})[port] > 0
    finally:
        rx.close()
        tx.close()
