from __future__ import annotations

import json

import pytest

from cli.main import main
from tests.logs.make_golden import GOLDEN, build_session


def test_analyze_golden_and_a_second_file_side_by_side(tmp_path, capsys):
    other = build_session(tmp_path / "short.mcap", ticks=20)
    out = tmp_path / "report"
    assert main(["analyze", str(GOLDEN), str(other), "-o", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "golden_session.mcap [dcl-sparse]" in text and "short.mcap [dcl-sparse]" in text
    assert "golden_session.mcap [baseline]" in text
    md = (out / "report.md").read_text()
    assert "| golden_session.mcap | baseline |" in md and "| short.mcap | dcl-sparse |" in md
    assert "![rmse_over_time](rmse_over_time.png)" in md
    for png in ("ale_over_time.png", "rmse_over_time.png", "per_robot_error.png"):
        assert (out / png).stat().st_size > 10_000
    doc = json.loads((out / "figures.json").read_text())
    assert [len(f["runs"]) for f in doc["files"]] == [2, 1]


def test_analyze_a_truncated_file_notes_the_cut(tmp_path, capsys):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(GOLDEN.read_bytes()[: GOLDEN.stat().st_size * 2 // 3])
    assert main(["analyze", str(cut), "-o", str(tmp_path / "r"), "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert "file is cut" in captured.err


@pytest.mark.parametrize(
    "argv_of",
    [
        lambda d: ["analyze", str(d / "missing.mcap"), "-o", str(d / "r")],
        lambda d: ["analyze", str(_write(d / "x.mcap", b"not mcap")), "-o", str(d / "r")],
        lambda d: ["analyze", str(GOLDEN), "--flip", "-1", "-o", str(d / "r")],
    ],
)
def test_bad_input_is_one_clear_line(argv_of, tmp_path, capsys):
    assert main(argv_of(tmp_path)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("dcl-gcs analyze: error:"), err


def _write(path, data: bytes):
    path.write_bytes(data)
    return path


@pytest.mark.slow
def test_a_fleet_on_two_local_dask_workers_gives_the_same_report(tmp_path, capsys):
    files = [str(build_session(tmp_path / f"s{k}.mcap", ticks=10 + k)) for k in range(3)]
    here, fleet = tmp_path / "here", tmp_path / "fleet"
    assert main(["analyze", *files, "-o", str(here), "--no-progress"]) == 0
    one = capsys.readouterr().out
    assert main(["analyze", *files, "-o", str(fleet), "--no-progress", "--workers", "2"]) == 0
    assert capsys.readouterr().out == one
    assert (fleet / "figures.json").read_text() == (here / "figures.json").read_text()
    assert (fleet / "report.md").read_text() == (here / "report.md").read_text()


def test_a_fleet_with_a_missing_file_or_a_bad_scheduler_fails_before_any_cluster(tmp_path, capsys):
    assert main(["analyze", str(tmp_path / "nope.mcap"), "--workers", "2"]) == 2
    assert "nope.mcap" in capsys.readouterr().err
    assert main(["analyze", str(GOLDEN), "--scheduler", "nonsense"]) == 2
    assert "tcp://HOST:PORT" in capsys.readouterr().err
