"""The pure parts of the sweep: plans, tasks, one task run in-process, the tables, the report."""

import math

import numpy as np
import pytest

from dcl_gcs.errors import ConfigError
from dcl_gcs.methods import METHODS
from dcl_gcs.solver import SolverConfig
from dcl_gcs.trials import run_batch
from experiments.plan import (
    EXPERIMENTS,
    NODES_PER_TASK,
    Point,
    Task,
    make_plan,
    parse_experiments,
    robot_counts,
    seed_chunks,
    uav_nodes,
)
from experiments.report import build_claims
from experiments.stats import series
from experiments.table import RESULT_COLUMNS, read_csv, result_key, write_csv
from experiments.work import execute, scenario_of, theorem_rows


def test_default_plan_is_the_papers_size():
    plan = make_plan("all", list(METHODS))
    assert [e.name for e in plan.experiments] == list(EXPERIMENTS)
    assert len(plan.seeds) >= 20 and plan.iterations == 2000
    assert plan.methods == tuple(METHODS)  # every registered method, new ones included
    by = {e.name: e for e in plan.experiments}
    assert {p.panel for p in by["beta"].points} == {"25 robots", "49 robots"}
    assert {p.n_robots for p in by["uav-placement"].points} == {25, 36}
    assert sorted({p.radius_m for p in by["sparsity"].points}) == [0.4, 0.67, 1.5]
    assert {p.formation for p in by["configuration"].points} == {"lattice", "random"}
    noise = [p.noise_std_m for p in by["noise"].points]
    assert noise[0] == 0.0 and noise[-1] == 0.3
    assert [p.n_robots for p in by["robots"].points] == [9, 16, 25, 36, 49, 64]
    # every trial of the plan is in exactly one task
    tasks = plan.tasks()
    assert sum(len(t.seeds) for t in tasks) == plan.n_trials


def test_quick_plan_is_small_and_max_robots_extends():
    quick = make_plan("all", ["baseline", "dcl-sparse"], quick=True)
    assert len(quick.seeds) == 3 and quick.iterations == 300
    assert quick.n_trials < 200
    big = make_plan("robots", ["baseline"], max_robots=150)
    assert [p.n_robots for p in big.experiments[0].points][-1] == 144
    assert robot_counts(10, quick=False) == [9]


@pytest.mark.parametrize("name", ["betta", "noise,bogus", ""])
def test_bad_experiment_name_is_a_config_error(name):
    with pytest.raises(ConfigError, match="unknown experiment"):
        parse_experiments(name)


def test_seed_chunks_bound_the_nodes_per_task():
    seeds = tuple(range(20))
    assert seed_chunks(seeds, 25) == [seeds]
    chunks = seed_chunks(seeds, 400)
    assert all(len(c) * 400 <= NODES_PER_TASK for c in chunks)
    assert sum(chunks, ()) == seeds


def test_uav_nodes_cover_each_distance_once_centre_to_corner():
    nodes = uav_nodes(25)
    dists = [d for _, d in nodes]
    assert dists == sorted(dists) and len(set(dists)) == len(dists)
    assert nodes[0] == (12, 0.0)  # the centre of a 5x5 lattice
    assert math.isclose(dists[-1], math.sqrt(0.5))  # a corner


def test_task_rows_are_run_batch_results():
    point = Point("noise", "R = 0.4", "noise_std_m", 0.1, "lattice", 25, 0.4, noise_std_m=0.1)
    task = Task(point, "dcl-sparse", (3, 4), alpha=0.5, iterations=150)
    out = execute(task)
    direct = run_batch(
        [scenario_of(point, s) for s in (3, 4)], "dcl-sparse", SolverConfig(iterations=150)
    )
    assert [r["ale"] for r in out.rows] == [r.ale for r in direct]
    assert all(set(RESULT_COLUMNS) <= set(r) for r in out.rows)
    assert {r["seed"] for r in out.rows} == {3, 4} and all(
        r["noise_std_m"] == 0.1 for r in out.rows
    )


def test_curve_task_records_ale_against_iteration():
    point = Point("sparsity", "R = 1.5", "iteration", 1.5, "lattice", 16, 1.5, record_every=25)
    out = execute(Task(point, "baseline", (0,), alpha=0.5, iterations=100))
    assert [r["iteration"] for r in out.rows] == [0, 25, 50, 75, 100]
    assert [r["x"] for r in out.rows] == [0.0, 25.0, 50.0, 75.0, 100.0]
    ales = [r["ale"] for r in out.rows]
    assert ales[-1] < ales[0]  # a dense graph converges


def test_table_round_trips_and_sorts(tmp_path):
    point = Point("robots", "R = 0.4", "robots", 9.0, "lattice", 9, 0.4)
    rows = execute(Task(point, "baseline", (1, 0), alpha=0.5, iterations=50)).rows
    path = write_csv(tmp_path / "r.csv", RESULT_COLUMNS, reversed(rows), key=result_key)
    back = read_csv(path)
    assert [r["seed"] for r in back] == [0, 1]
    assert back[0]["ale"] == next(r["ale"] for r in rows if r["seed"] == 0)  # exact floats
    assert back[0]["diverged"] is False and back[0]["robots"] == 9


def test_theorem_bounds_per_beta_panel():
    plan = make_plan("beta", ["dcl-sparse"], quick=True)
    rows = theorem_rows(list(plan.experiments[0].points))
    assert [r["robots"] for r in rows] == [25, 49]
    assert all(r["s1_edges"] > 0 and np.isfinite(r["median_upper"]) for r in rows)


def _rows(experiment, x_name, xs, ale_of):
    return [
        {
            "experiment": experiment,
            "panel": "p",
            "x_name": x_name,
            "x": float(x),
            "method": m,
            "seed": s,
            "iteration": 10,
            "iterations": 10,
            "ale": float(ale_of(m, x) + s),
            "diverged": False,
        }
        for x in xs
        for m in ("baseline", "emitter", "s1", "dcl-sparse")
        for s in range(3)
    ]


def test_report_verdicts_follow_the_numbers():
    methods = ["baseline", "emitter", "s1", "dcl-sparse"]
    good = _rows(
        "noise",
        "noise_std_m",
        [0, 0.1, 0.3],
        lambda m, x: 1 + x if m == "dcl-sparse" else 100 + 300 * x,
    )
    bad = _rows(
        "noise", "noise_std_m", [0, 0.1, 0.3], lambda m, x: 500 if m == "dcl-sparse" else 100
    )
    noise_good = next(c for c in build_claims(good, [], methods) if "noise" in c.title)
    noise_bad = next(c for c in build_claims(bad, [], methods) if "noise" in c.title)
    assert noise_good.verdict == "supported" and noise_bad.verdict == "not supported"
    assert "2.0" in noise_good.summary  # dcl-sparse median at noise 0 (1 + seed 1)
    missing = next(c for c in build_claims(good, [], methods) if "robots" in c.title)
    assert missing.verdict == "not evaluated"
    assert series(good, "noise")["p"]["dcl-sparse"].median.tolist() == [2.0, 2.1, 2.3]
