"""A whole sweep: plan -> Dask tasks -> tables -> figures -> REPORT.md (what the command runs)."""

from __future__ import annotations

import logging
import math
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from dcl_gcs.errors import ConfigError
from experiments.figures import plot_curves, plot_formation_from_table
from experiments.plan import Plan
from experiments.report import Claim, write_report
from experiments.rows import BoundRow, PositionRow, ResultRow
from experiments.runner import dask_client, default_workers, run_tasks
from experiments.table import position_key, read_csv, result_key, write_csv
from experiments.work import theorem_rows

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SweepResult:
    """What a sweep wrote, and how long its parts took (s)."""

    out_dir: Path
    results_csv: Path
    figures: list[Path]
    report: Path
    claims: list[Claim]
    n_tasks: int
    n_rows: int
    compute_s: float
    wall_s: float


def prepare_out(out_dir: Path) -> Path:
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create output directory {out_dir}: {exc.strerror}") from None
    return out_dir


def clear_outputs(out_dir: Path) -> None:
    """Remove a previous sweep's files (only the names a sweep writes) so none go stale."""
    for name in ("results.csv", "positions.csv", "theorem_bounds.csv", "REPORT.md"):
        (out_dir / name).unlink(missing_ok=True)
    for fig in out_dir.glob("fig_*.png"):
        fig.unlink()


def compute(
    plan: Plan, scheduler: str | None, workers: int | None, progress: bool
) -> tuple[list[ResultRow], list[PositionRow], float]:
    """Run every task of the plan on Dask; (result rows, position rows, compute seconds)."""
    tasks = plan.tasks()
    with dask_client(scheduler, workers) as client:
        t0 = time.perf_counter()
        outputs = run_tasks(client, tasks, progress=progress)
        compute_s = time.perf_counter() - t0
    rows = [r for o in outputs for r in o.rows]
    positions = [p for o in outputs for p in o.positions]
    return rows, positions, compute_s


def _ale_or_inf(row: ResultRow) -> float:
    return row.ale if math.isfinite(row.ale) else math.inf


def median_seed(rows: list[ResultRow], experiment: str, methods: list[str]) -> int:
    """The seed whose dcl-sparse ALE is the (lower) median: a representative, not a best case."""
    method = "dcl-sparse" if "dcl-sparse" in methods else methods[0]
    mine = sorted(
        (_ale_or_inf(r), r.seed) for r in rows if r.experiment == experiment and r.method == method
    )
    return mine[(len(mine) - 1) // 2][1]


def run_sweep(
    plan: Plan,
    out_dir: Path,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    publish: Path | None = None,
    command: str = "",
) -> SweepResult:
    """Run the plan and write results.csv, positions.csv, theorem_bounds.csv, figures, REPORT.md.

    publish: also copy REPORT.md and the figures there (e.g. docs/sweep).
    """
    t_start = time.perf_counter()
    out = prepare_out(out_dir)
    rows, positions, compute_s = compute(plan, scheduler, workers, progress)
    clear_outputs(out)
    results_csv = write_csv(out / "results.csv", ResultRow, rows, key=result_key)
    if positions:
        write_csv(out / "positions.csv", PositionRow, positions, key=position_key)
    beta = [e for e in plan.experiments if e.name == "beta"]
    bounds = theorem_rows(list(beta[0].points)) if beta else []
    if bounds:
        write_csv(out / "theorem_bounds.csv", BoundRow, bounds)
    # Figures and the report are drawn from the tables as written, so they show the table.
    table = read_csv(results_csv, ResultRow)
    pos_table = read_csv(out / "positions.csv", PositionRow) if positions else []
    figures: list[Path] = []
    methods = list(plan.methods)
    for exp in plan.experiments:
        if exp.name == "formation":
            figures.append(
                plot_formation_from_table(exp.points[0], pos_table, methods, plan.seeds[0], out)
            )
        else:
            figures.append(plot_curves(exp, table, methods, out, bounds, len(plan.seeds)))
    wall_s = time.perf_counter() - t_start
    info: dict[str, object] = {
        "tasks": len(plan.tasks()),
        "trials": plan.n_trials,
        "scheduler": scheduler
        or f"LocalCluster of {workers or default_workers()} worker processes",
        "compute": f"{compute_s:.1f} s",
        "wall": f"{wall_s:.1f} s",
    }
    if command:
        info["command"] = f"`{command}`"
    report = out / "REPORT.md"
    claims = write_report(report, plan, table, bounds, info, [f.name for f in figures])
    if publish is not None:
        prepare_out(publish)
        for f in [report, *figures]:
            shutil.copy2(f, publish / f.name)
    return SweepResult(
        out, results_csv, figures, report, claims, len(plan.tasks()), len(table), compute_s, wall_s
    )
