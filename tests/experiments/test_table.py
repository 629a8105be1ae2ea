"""The results tables: typed rows written and read back exactly, in a fixed order."""

import pytest

from experiments import SweepError
from experiments.plan import Point, Task
from experiments.rows import BoundRow, PositionRow, ResultRow
from experiments.table import RESULT_COLUMNS, read_csv, result_key, write_csv
from experiments.work import execute


def test_table_round_trips_and_sorts(tmp_path):
    point = Point("robots", "R = 0.4", "robots", 9.0, "lattice", 9, 0.4)
    rows = execute(Task(point, "baseline", (1, 0), alpha=0.5, iterations=50)).rows
    path = write_csv(tmp_path / "r.csv", ResultRow, reversed(rows), key=result_key)
    assert path.read_text().splitlines()[0] == ",".join(RESULT_COLUMNS)
    back = read_csv(path, ResultRow)
    assert [r.seed for r in back] == [0, 1]
    assert back == sorted(rows, key=result_key)  # every field exact, floats included
    assert back[0].diverged is False and back[0].robots == 9


def test_positions_and_bounds_round_trip(tmp_path):
    pos = [PositionRow("formation", "s1", 0, 3, True, 0.25, 0.5, 0.1 / 3, -2.0, float("nan"))]
    bound = [BoundRow("25 robots", 25, 0.4, 0.05, 96, 19.999999999999993, 2.84, 20.0, 2.47)]
    back_pos = read_csv(write_csv(tmp_path / "p.csv", PositionRow, pos), PositionRow)
    assert back_pos[0].estimate_x_m == 0.1 / 3 and back_pos[0].is_uav is True
    assert back_pos[0].ale != back_pos[0].ale  # NaN survives
    assert read_csv(write_csv(tmp_path / "b.csv", BoundRow, bound), BoundRow) == bound


def test_a_table_of_another_kind_is_refused(tmp_path):
    bound = [BoundRow("25 robots", 25, 0.4, 0.05, 96, 1.0, 2.0, 1.0, 2.0)]
    path = write_csv(tmp_path / "b.csv", BoundRow, bound)
    with pytest.raises(SweepError, match="not those of a ResultRow table"):
        read_csv(path, ResultRow)
