"""Plans: the points each figure needs, the seeds, the tasks (pure, nothing runs)."""

import math

import pytest

from dcl_gcs.errors import ConfigError
from dcl_gcs.methods import METHODS
from experiments.plan import (
    EXPERIMENTS,
    NODES_PER_TASK,
    make_plan,
    parse_experiments,
    robot_counts,
    seed_chunks,
    uav_nodes,
)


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
