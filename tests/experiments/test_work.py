"""One task run in-process: its rows are run_batch's results; Theorem 1's bound rows."""

import numpy as np

from dcl_gcs.solver import SolverConfig
from dcl_gcs.trials import run_batch
from experiments.plan import Point, Task, make_plan
from experiments.rows import ResultRow
from experiments.work import execute, scenario_of, theorem_rows


def test_task_rows_are_run_batch_results():
    point = Point("noise", "R = 0.4", "noise_std_m", 0.1, "lattice", 25, 0.4, noise_std_m=0.1)
    task = Task(point, "dcl-sparse", (3, 4), alpha=0.5, iterations=150)
    out = execute(task)
    direct = run_batch(
        [scenario_of(point, s) for s in (3, 4)], "dcl-sparse", SolverConfig(iterations=150)
    )
    assert [r.ale for r in out.rows] == [r.ale for r in direct]
    assert all(isinstance(r, ResultRow) and r.is_final for r in out.rows)
    assert {r.seed for r in out.rows} == {3, 4} and all(r.noise_std_m == 0.1 for r in out.rows)
    assert out.positions == []


def test_curve_task_records_ale_against_iteration():
    point = Point("sparsity", "R = 1.5", "iteration", 1.5, "lattice", 16, 1.5, record_every=25)
    out = execute(Task(point, "baseline", (0,), alpha=0.5, iterations=100))
    assert [r.iteration for r in out.rows] == [0, 25, 50, 75, 100]
    assert [r.x for r in out.rows] == [0.0, 25.0, 50.0, 75.0, 100.0]
    assert [r.is_final for r in out.rows] == [False] * 4 + [True]
    ales = [r.ale for r in out.rows]
    assert ales[-1] < ales[0]  # a dense graph converges


def test_formation_task_keeps_every_nodes_estimate():
    point = Point("formation", "R = 0.4", "radius_m", 0.4, "lattice", 9, 0.4, keep_positions=True)
    out = execute(Task(point, "baseline", (0,), alpha=0.5, iterations=50))
    assert [p.node for p in out.positions] == list(range(9))
    assert sum(p.is_uav for p in out.positions) == 1
    assert all(p.ale == out.rows[0].ale for p in out.positions)


def test_theorem_bounds_per_beta_panel():
    plan = make_plan("beta", ["dcl-sparse"], quick=True)
    rows = theorem_rows(list(plan.experiments[0].points))
    assert [r.robots for r in rows] == [25, 49]
    assert all(r.s1_edges > 0 and np.isfinite(r.median_upper) for r in rows)
