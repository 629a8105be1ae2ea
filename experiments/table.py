"""The results tables as CSV (no extra dependency), written in a fixed row order.

results.csv        one row per trial (and per recorded iteration for the sparsity curves)
positions.csv      the formation experiment: every node's truth and final estimate
theorem_bounds.csv Theorem 1's beta bounds for the beta experiment's scenarios

Floats are written with `repr` (round-trip exact) and rows sorted by their key, so the same
seeds give byte-identical files whatever the scheduling.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from pathlib import Path

from experiments.plan import EXPERIMENTS

Row = dict[str, object]

RESULT_COLUMNS = (
    "experiment",
    "panel",
    "x_name",
    "x",
    "method",
    "seed",
    "iteration",
    "formation",
    "robots",
    "side_m",
    "radius_m",
    "noise_std_m",
    "uav_node",
    "uav_distance_m",
    "alpha",
    "beta",
    "iterations",
    "ale",
    "rmse_m",
    "diverged",
)
POSITION_COLUMNS = (
    "experiment",
    "method",
    "seed",
    "node",
    "is_uav",
    "truth_x_m",
    "truth_y_m",
    "estimate_x_m",
    "estimate_y_m",
    "ale",
)
BOUND_COLUMNS = (
    "panel",
    "robots",
    "radius_m",
    "eta",
    "s1_edges",
    "median_lower",
    "median_upper",
    "feasible_lower",
    "feasible_upper",
)
_INTS = {"seed", "iteration", "robots", "uav_node", "iterations", "node", "s1_edges"}
_BOOLS = {"diverged", "is_uav"}
_STRS = {"experiment", "panel", "x_name", "method", "formation"}


def _cell(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _parse(column: str, text: str) -> object:
    if column in _STRS:
        return text
    if column in _BOOLS:
        return text == "true"
    if column in _INTS:
        return int(text)
    return float(text)


def result_key(row: Row) -> tuple:
    exp = str(row["experiment"])
    order = EXPERIMENTS.index(exp) if exp in EXPERIMENTS else len(EXPERIMENTS)
    return (order, exp, row["panel"], row["x"], row["method"], row["seed"], row["iteration"])


def position_key(row: Row) -> tuple:
    return (row["experiment"], row["method"], row["seed"], row["node"])


def write_csv(path: Path, columns: Sequence[str], rows: Iterable[Row], key=None) -> Path:
    """Write rows (dicts with at least `columns`) sorted by `key`; returns the path."""
    ordered = sorted(rows, key=key) if key is not None else list(rows)
    with path.open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(columns)
        for row in ordered:
            w.writerow([_cell(row[c]) for c in columns])
    return path


def read_csv(path: Path) -> list[Row]:
    """Rows back with their types (ints, floats, bools, strings)."""
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        return [{k: _parse(k, v) for k, v in rec.items()} for rec in reader]


def finite(values: Iterable[object]) -> list[float]:
    out: list[float] = []
    for v in values:
        f = float(v)  # type: ignore[arg-type]
        if math.isfinite(f):
            out.append(f)
    return out
