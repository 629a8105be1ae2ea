"""One task on a worker: a batch of trials of one point and one method, run vectorised.

`execute` is what Dask runs. It rebuilds the scenarios from their seeds (a task ships only
its small spec), runs them with `run_batch` (one disjoint-union problem; a method that is not
batchable runs trial by trial inside `run_batch`) and returns typed rows for the tables (`rows.py`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dcl_gcs.metrics import ale, aligned_rmse
from dcl_gcs.scenario import Scenario, make_scenario
from dcl_gcs.solver import SolverConfig
from dcl_gcs.trials import run_batch
from experiments.plan import Point, Task
from experiments.rows import BoundRow, PositionRow, ResultRow


@dataclass(frozen=True)
class TaskOutput:
    """rows: one per trial (and per recorded iteration); positions: one per trial and node."""

    rows: list[ResultRow]
    positions: list[PositionRow] = field(default_factory=list)


def scenario_of(point: Point, seed: int, side_m: float = 1.0) -> Scenario:
    """The scenario of one point and seed (the same on every machine)."""
    return make_scenario(
        formation=point.formation,
        n_robots=point.n_robots,
        side_m=side_m,
        radius_m=point.radius_m,
        noise_std_m=point.noise_std_m,
        emitter=point.emitter,
        seed=seed,
    )


def uav_distance_m(scenario: Scenario) -> float:
    """Distance of the UAV node from the centroid of the formation; NaN without a UAV."""
    if scenario.emitter is None:
        return float("nan")
    truth = scenario.truth_m
    return float(np.linalg.norm(truth[scenario.emitter] - truth.mean(axis=0)))


def _result_row(
    task: Task,
    scenario: Scenario,
    x: float,
    iteration: int,
    ale_value: float,
    rmse_m: float,
    diverged: bool,
) -> ResultRow:
    p = task.point
    return ResultRow(
        experiment=p.experiment,
        panel=p.panel,
        x_name=p.x_name,
        x=x,
        method=task.method,
        seed=scenario.seed,
        iteration=iteration,
        formation=p.formation,
        robots=scenario.n_nodes,
        side_m=scenario.side_m,
        radius_m=p.radius_m,
        noise_std_m=p.noise_std_m,
        uav_node=-1 if scenario.emitter is None else scenario.emitter,
        uav_distance_m=uav_distance_m(scenario),
        alpha=task.alpha,
        beta=p.beta,
        iterations=task.iterations,
        ale=ale_value,
        rmse_m=rmse_m,
        diverged=diverged,
    )


def execute(task: Task) -> TaskOutput:
    """Run the task's trials as one batch: its result rows and, if kept, position rows."""
    p = task.point
    scenarios = [scenario_of(p, s, task.side_m) for s in task.seeds]
    cfg = SolverConfig(alpha=task.alpha, beta=p.beta, iterations=task.iterations)
    curves: list[tuple[int, list[float], list[float]]] = []

    def record(it: int, estimates: list[np.ndarray]) -> None:
        if it >= task.iterations:
            return  # the final row comes from the result itself
        ales, rmses = [], []
        for sc, est in zip(scenarios, estimates, strict=True):
            frozen = not est.any()  # a diverged trial is frozen at zeros
            ales.append(float("nan") if frozen else ale(sc.truth_m, est))
            rmses.append(float("nan") if frozen else aligned_rmse(sc.truth_m, est))
        curves.append((it, ales, rmses))

    results = run_batch(
        scenarios,
        task.method,
        cfg,
        on_iteration=record if p.record_every else None,
        record_every=p.record_every,
    )
    rows: list[ResultRow] = []
    positions: list[PositionRow] = []
    for t, (sc, res) in enumerate(zip(scenarios, results, strict=True)):
        for it, ales, rmses in curves:
            x = float(it) if p.x_name == "iteration" else p.x
            rows.append(_result_row(task, sc, x, it, ales[t], rmses[t], False))
        x_final = float(task.iterations) if p.x_name == "iteration" else p.x
        rows.append(
            _result_row(task, sc, x_final, task.iterations, res.ale, res.rmse_m, res.diverged)
        )
        if p.keep_positions:
            for node in range(sc.n_nodes):
                positions.append(
                    PositionRow(
                        experiment=p.experiment,
                        method=task.method,
                        seed=sc.seed,
                        node=node,
                        is_uav=node == sc.emitter,
                        truth_x_m=float(sc.truth_m[node, 0]),
                        truth_y_m=float(sc.truth_m[node, 1]),
                        estimate_x_m=float(res.estimate_m[node, 0]),
                        estimate_y_m=float(res.estimate_m[node, 1]),
                        ale=res.ale,
                    )
                )
    return TaskOutput(rows, positions)


def theorem_rows(points: list[Point], eta: float = 0.05) -> list[BoundRow]:
    """Theorem 1's beta bounds for each panel's scenario (seed 0, noise-free truth)."""
    from dcl_gcs.graph import measure, s1_edges
    from dcl_gcs.theorem import beta_bounds

    rows: list[BoundRow] = []
    for p in {pt.panel: pt for pt in points}.values():
        sc = scenario_of(p, 0)
        b = beta_bounds(sc.truth_m, s1_edges(measure(sc, with_emitter=False)), eta=eta)
        lo, hi = b.feasible
        rows.append(
            BoundRow(
                panel=p.panel,
                robots=sc.n_nodes,
                radius_m=p.radius_m,
                eta=eta,
                s1_edges=int(b.lower.size),
                median_lower=b.median_lower,
                median_upper=b.median_upper,
                feasible_lower=lo,
                feasible_upper=hi,
            )
        )
    return rows
