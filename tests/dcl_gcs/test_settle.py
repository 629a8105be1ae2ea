"""The settled test, per swarm and per robot (`dcl_gcs.settle`)."""

import numpy as np

from dcl_gcs import settle
from dcl_gcs.central import non_neighbour_pairs
from dcl_gcs.methods import build_problem, get_method
from dcl_gcs.scenario import Scenario, make_scenario
from dcl_gcs.solver import SolverConfig
from dcl_gcs.trials import measured_graph

Parts = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]


def _parts(seed: int = 0) -> tuple[Scenario, Parts]:
    """A scenario and settle's arguments after x: its ranges, its hinge pairs and R."""
    sc = make_scenario("random", 60, radius_m=0.3, noise_std_m=0.01, seed=seed)
    p = build_problem(measured_graph(sc), get_method("central"), SolverConfig(), sc.radius_m)
    a, b = non_neighbour_pairs(p)
    return sc, (p.edge_i, p.edge_j, p.target_m, a, b, sc.radius_m)


def test_the_truth_is_settled_everywhere_and_a_random_start_nowhere():
    sc, parts = _parts()
    assert settle.is_settled(sc.truth_m, *parts)
    assert not settle.unsettled_nodes(sc.truth_m, *parts).any()
    rng = np.random.default_rng(0)
    start = rng.uniform(0, 1, sc.truth_m.shape)
    assert not settle.is_settled(start, *parts)
    assert settle.unsettled_nodes(start, *parts).mean() > 0.9


def test_one_robot_off_unsettles_it_and_its_partners_only():
    sc, parts = _parts()
    x = sc.truth_m.copy()
    x[7] += [0.4, 0.3]  # more than R away from where its ranges put it
    bad = settle.unsettled_nodes(x, *parts)
    assert bad[7]
    ri, rj, _, a, b, _ = parts
    partners = set(ri[rj == 7]) | set(rj[ri == 7]) | set(a[b == 7]) | set(b[a == 7])
    assert set(np.flatnonzero(bad)) <= partners | {7}
    assert bad.sum() < 20  # the rest of the swarm (60 robots) stays settled


def test_every_robot_settled_means_the_swarm_is():
    for seed in range(4):
        sc, parts = _parts(seed)
        rng = np.random.default_rng(seed)
        for noise in (0.01, 0.03, 0.06, 0.1):
            x = sc.truth_m + rng.normal(0, noise, sc.truth_m.shape)
            bad, settled = settle.settle_state(x, *parts, True)  # per robot
            assert settled == settle.is_settled(x, *parts)
            if not bad.any():
                assert settled


def test_a_non_finite_estimate_is_unsettled_everywhere():
    sc, parts = _parts()
    x = sc.truth_m.copy()
    x[3] = np.nan
    assert settle.unsettled_nodes(x, *parts).all()
    assert not settle.is_settled(x, *parts)
