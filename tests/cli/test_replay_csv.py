"""`dcl-gcs replay FILE.csv`: ranges from another tool's CSV, through the one driver."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cli.main import main
from dcl_gcs.metrics import aligned_rmse
from logs.replay_source import read_estimates


def write_ranges(path: Path, seconds: float = 4.0, extra: str = "") -> np.ndarray:
    """12 robots in a unit square, every pair within 0.6 m ranging at 10 Hz, noise-free."""
    truth = np.random.default_rng(1).uniform(0, 1, (12, 2))
    rows = ["t_s,from,to,range_m,std_m"]
    for k in range(int(seconds * 10)):
        for i in range(12):
            for j in range(i + 1, 12):
                d = float(np.linalg.norm(truth[i] - truth[j]))
                if d < 0.6:
                    rows.append(f"{k / 10 + i / 1000:.3f},{i + 1},{j + 1},{d:.6f},0.01")
    path.write_text("\n".join(rows) + "\n" + extra)
    return truth


def test_localizes_from_a_csv_and_counts_unusable_rows(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    truth = write_ranges(tmp_path / "r.csv", extra="3.95,1,2,nan,0.01\n")
    argv = ["replay", str(tmp_path / "r.csv"), "--radius", "0.6", "--methods", "central"]
    assert main([*argv, "-o", str(tmp_path)]) == 0
    assert "(non_finite 1 rejected), 12 robots" in capsys.readouterr().out
    est = read_estimates(tmp_path / "r.central.mcap")[-1]
    assert sorted(est.robot_ids) == list(range(1, 13)) and est.tick >= 40
    assert aligned_rmse(truth[np.array(est.robot_ids) - 1], est.position_m) < 1e-3


def test_cli_writes_a_recording_per_method(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    write_ranges(tmp_path / "r.csv", seconds=1.0)
    argv = ["replay", str(tmp_path / "r.csv"), "--radius", "0.6", "--methods", "dcl-mds,central"]
    assert main([*argv, "-o", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "dcl-mds:" in out and "central:" in out and "12 robots" in out
    for method in ("dcl-mds", "central"):
        estimates = read_estimates(tmp_path / "out" / f"r.{method}.mcap")
        assert estimates and {e.method for e in estimates} == {method}


def test_a_file_without_ranges_is_one_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "r.csv").write_text("t_s,from,to,range_m\n")
    assert main(["replay", str(tmp_path / "r.csv")]) == 2
    assert "no ranges in the file" in capsys.readouterr().err
