"""The calibration CSV of the empirical error model: columns by name, one clear error."""

from __future__ import annotations

from pathlib import Path

import pytest

from dcl_gcs.errors import ConfigError
from logs.calibration_csv import load_calibration_csv


def test_columns_are_found_by_name_and_comments_skipped(tmp_path: Path) -> None:
    p = tmp_path / "cal.csv"
    p.write_text("# a DWM1000 pair\nerr_m,true_m\n0.01,1.0\n-0.02,2.5\n")
    true_m, err_m = load_calibration_csv(str(p))
    assert true_m.tolist() == [1.0, 2.5] and err_m.tolist() == [0.01, -0.02]


@pytest.mark.parametrize(
    ("text", "why"),
    [("", "empty"), ("a,b\n1,2\n", "header"), ("true_m,err_m\n1,x\n", "numbers")],
)
def test_a_bad_file_says_what_is_wrong(tmp_path: Path, text: str, why: str) -> None:
    p = tmp_path / "cal.csv"
    p.write_text(text)
    with pytest.raises(ConfigError, match=why):
        load_calibration_csv(str(p))
    with pytest.raises(ConfigError, match="not found"):
        load_calibration_csv(str(tmp_path / "missing.csv"))
