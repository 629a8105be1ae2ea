"""logs.csv_ranges: another tool's CSV of ranges; a bad file is one clear error."""

from __future__ import annotations

from pathlib import Path

import pytest

from dcl_gcs.errors import ConfigError
from logs.csv_ranges import csv_ranges


def test_rows_become_range_reports(tmp_path: Path) -> None:
    (tmp_path / "r.csv").write_text("t_s,from,to,range_m,std_m\n0.5,1,2,0.25,0.01\n0.5,2,3,nan,\n")
    a, b = csv_ranges(tmp_path / "r.csv")
    assert (a.t_ns, a.source_id, a.target_id, a.range_m, a.std_m) == (500_000_000, 1, 2, 0.25, 0.01)
    assert b.problem() == "non_finite" and b.std_m == 0.0  # kept for the session to count


@pytest.mark.parametrize(
    ("text", "why"),
    [
        ("t,a,b,r\n0,1,2,0.5\n", "header lacks t_s, from, to, range_m"),
        ("t_s,from,to,range_m\n0,1,2,0.5\n0.1,one,2,0.5\n", "r.csv:3: not a range row"),
        ("t_s,from,to,range_m\n1,1,2,0.5\n0.5,1,3,0.5\n", "r.csv:3: t_s goes back in time"),
    ],
)
def test_a_bad_file_is_one_clear_error(tmp_path: Path, text: str, why: str) -> None:
    (tmp_path / "r.csv").write_text(text)
    with pytest.raises(ConfigError, match=why):
        list(csv_ranges(tmp_path / "r.csv"))
