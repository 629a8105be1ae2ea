"""The results tables as CSV (no extra dependency), written in a fixed row order.

results.csv        one row per trial (and per recorded iteration for the sparsity curves)
positions.csv      the formation experiment: every node's truth and final estimate
theorem_bounds.csv Theorem 1's beta bounds for the beta experiment's scenarios

Each table's columns are the fields of its row type (`rows.py`). Floats are written with
`repr` (round-trip exact) and rows sorted by their key, so the same seeds give byte-identical
files whatever the scheduling.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Iterable
from dataclasses import fields
from pathlib import Path
from typing import Any, TypeVar, get_type_hints

from experiments import SweepError
from experiments.plan import EXPERIMENTS
from experiments.rows import BoundRow, PositionRow, ResultRow

Row = TypeVar("Row", ResultRow, PositionRow, BoundRow)


def columns(cls: type[Row]) -> tuple[str, ...]:
    """The table's columns: the row type's fields, in order."""
    return tuple(f.name for f in fields(cls))


RESULT_COLUMNS = columns(ResultRow)
POSITION_COLUMNS = columns(PositionRow)
BOUND_COLUMNS = columns(BoundRow)


def _cell(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _parser(kind: type) -> Callable[[str], Any]:
    if kind is bool:
        return lambda text: text == "true"
    if kind is int:
        return int
    if kind is float:
        return float
    return str


def result_key(row: ResultRow) -> tuple[int, str, str, float, str, int, int]:
    exp = row.experiment
    order = EXPERIMENTS.index(exp) if exp in EXPERIMENTS else len(EXPERIMENTS)
    return (order, exp, row.panel, row.x, row.method, row.seed, row.iteration)


def position_key(row: PositionRow) -> tuple[str, str, int, int]:
    return (row.experiment, row.method, row.seed, row.node)


def write_csv(
    path: Path, cls: type[Row], rows: Iterable[Row], key: Callable[[Row], Any] | None = None
) -> Path:
    """Write rows of type `cls` (one column per field) sorted by `key`; returns the path."""
    ordered = sorted(rows, key=key) if key is not None else list(rows)
    cols = columns(cls)
    with path.open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(cols)
        for row in ordered:
            w.writerow([_cell(getattr(row, c)) for c in cols])
    return path


def read_csv(path: Path, cls: type[Row]) -> list[Row]:
    """Rows of type `cls` back, each column parsed by its field's type."""
    hints = get_type_hints(cls)
    cols = columns(cls)
    parse = {name: _parser(hints[name]) for name in cols}
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        if tuple(reader.fieldnames or ()) != cols:
            raise SweepError(f"{path}: its columns are not those of a {cls.__name__} table")
        return [cls(**{k: parse[k](v) for k, v in rec.items()}) for rec in reader]


def finite(values: Iterable[float]) -> list[float]:
    out: list[float] = []
    for v in values:
        f = float(v)
        if math.isfinite(f):
            out.append(f)
    return out
