import numpy as np
import pytest

from dcl_gcs import central
from dcl_gcs.engine import EngineConfig, Localizer
from dcl_gcs.errors import ConfigError
from dcl_gcs.methods import build_problem, get_method
from dcl_gcs.metrics import ale, crlb_rmse
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import Problem, SolverConfig
from dcl_gcs.trials import initial_estimates, measured_graph, run_trial
from tests.dcl_gcs.driving import drive

CFG = SolverConfig()


def problem_of(sc):
    return build_problem(measured_graph(sc), get_method("central"), CFG, sc.radius_m)


def chain_problem(radius_m=1.5):
    """0 - 1 - 2 with unit ranges; 0 and 2 are not neighbours, so the unit disk says >= R."""
    e = np.array([0, 1])
    return Problem(3, e, e + 1, np.ones(2), np.ones(2), np.zeros(2, dtype=bool), radius_m)


def test_dense_noise_free_graph_converges_to_the_truth():
    sc = make_scenario("random", 16, radius_m=1.5, seed=4)
    res = run_trial(sc, "central", CFG)
    assert res.ale < 1e-6 and res.rmse_m < 1e-8


def test_same_inputs_give_bit_identical_estimates():
    sc = make_scenario(radius_m=0.4, noise_std_m=0.05, seed=2)
    p, x0 = problem_of(sc), initial_estimates(sc)
    a = central.solve(p, x0, CFG, None).estimate_m
    b = central.solve(problem_of(sc), x0.copy(), CFG, None).estimate_m
    assert np.array_equal(a, b)


@pytest.mark.parametrize("seed", range(4))
def test_random_and_degenerate_starts_give_finite_estimates(seed):
    sc = make_scenario("random", 25, radius_m=0.4, noise_std_m=0.1, seed=seed)
    p = problem_of(sc)
    rng = np.random.default_rng(seed)
    for x0 in (rng.normal(0, 100, (25, 2)), np.zeros((25, 2)), np.full((25, 2), np.nan)):
        est = central.solve(p, x0, CFG, 30).estimate_m
        assert np.isfinite(est).all()


def test_the_hinge_pushes_non_neighbours_apart():
    p = chain_problem(radius_m=1.5)
    folded = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]])  # ranges exact, 0 and 2 at 0 m
    assert central.cost(p, folded) > 0.5  # the fold costs through the hinge alone
    res = central.solve(p, folded, CFG, None)
    d02 = np.linalg.norm(res.estimate_m[2] - res.estimate_m[0])
    assert d02 >= 1.5 - 1e-6 and res.residual_m < 1e-6


def test_non_neighbour_pairs_are_the_complement_of_the_edges():
    a, b = central.non_neighbour_pairs(chain_problem())
    assert a.tolist() == [0] and b.tolist() == [2]


def test_wrong_start_shape_is_a_config_error():
    with pytest.raises(ConfigError, match="start estimate"):
        central.solve(chain_problem(), np.zeros((2, 2)), CFG, None)


def test_warm_start_through_the_localizer_converges_and_keeps_its_frame():
    sc = make_scenario(radius_m=0.4, noise_std_m=0.02, seed=5)
    eng = Localizer(EngineConfig(method="central", radius_m=0.4))
    est = drive(eng, sc, ticks=5)
    truth = sc.truth_m[[r - 1 for r in est.robot_ids]]
    assert ale(truth, est.position_m) < 15.0
    again = drive(eng, sc, ticks=1)
    assert np.abs(again.position_m - est.position_m).max() < 1e-6  # no frame jump
    ref = run_trial(sc, "central", CFG)
    assert ale(truth, est.position_m) <= 1.01 * ref.ale + 1e-9


def test_targets_on_a_few_seeds():
    """The issue's reference numbers, quickly: far below dcl-sparse, near the CRLB."""
    ale_c, ale_d, rmse, bound = [], [], [], []
    for seed in range(3):
        sc = make_scenario(radius_m=0.4, noise_std_m=0.05, seed=seed)
        ale_c.append(run_trial(sc, "central", CFG).ale)
        ale_d.append(run_trial(sc, "dcl-sparse", SolverConfig(iterations=1000)).ale)
        dense = make_scenario(radius_m=1.5, noise_std_m=0.05, seed=seed)
        rmse.append(run_trial(dense, "central", CFG).rmse_m)
        bound.append(crlb_rmse(dense.truth_m, measured_graph(dense), 0.05))
    assert np.median(ale_c) < 0.5 * np.median(ale_d)
    assert np.median(rmse) <= 1.2 * np.median(bound)


@pytest.mark.slow
def test_fold_repair_finds_the_cheaper_minimum():
    """A robot flipped across the line of its two neighbours is flipped back."""
    from dcl_gcs.error_models import Uwb
    from dcl_gcs.methods import get_method
    from dcl_gcs.metrics import aligned_rmse as rmse
    from dcl_gcs.trials import initial_estimates, scenario_problem

    worse = 0
    for seed in range(12):
        sc = make_scenario("random", 25, 20.0, 8.0, 0.0, "boundary", seed=seed, errors=Uwb())
        p = scenario_problem(sc, get_method("central"), CFG)
        x0 = initial_estimates(sc)
        plain_loss = SolverConfig(loss="plain")
        before = central.solve(p, x0, plain_loss, None, repair=False).estimate_m
        after = central.solve(p, x0, plain_loss, None).estimate_m
        assert central.cost(p, after) <= central.cost(p, before) + 1e-9  # the plain objective
        plain = central.solve(p, x0, CFG, None, repair=False).estimate_m
        fixed = central.solve(p, x0, CFG, None).estimate_m
        worse += rmse(sc.truth_m, fixed) > rmse(sc.truth_m, plain) + 1e-3
    assert worse <= 1


def _big_problem(n: int, seed: int = 2) -> tuple[Problem, np.ndarray]:
    import math

    from dcl_gcs.graph import measure

    sc = make_scenario(
        "random", n, side_m=math.sqrt(n / 4), radius_m=1.5, noise_std_m=0.01, seed=seed
    )
    p = build_problem(measure(sc, True), get_method("central"), SolverConfig(), 1.5)
    return p, sc.truth_m


def test_close_non_neighbours_from_the_k_d_tree_are_the_all_pairs_ones_near_enough():
    p, truth = _big_problem(400)
    assert p.n_nodes > central.KD_TREE_FROM
    x = truth + np.random.default_rng(1).normal(0, 0.5, truth.shape)
    a, b = central.close_non_neighbours(p, x)
    ua, ub = central.non_neighbour_pairs(p)
    near = np.sqrt(np.sum((x[ub] - x[ua]) ** 2, axis=1)) < p.radius_m
    assert a.size > 0
    assert np.array_equal(a, ua[near]) and np.array_equal(b, ub[near])


def test_landmark_mds_starts_about_as_well_as_full_mds(monkeypatch):
    from dcl_gcs.metrics import aligned_rmse

    p, truth = _big_problem(600)
    full = central.mds_map(p)
    monkeypatch.setattr(central, "LANDMARK_FROM", 100)
    landmark = central.mds_map(p)
    assert not np.array_equal(full, landmark)
    assert aligned_rmse(truth, landmark) < 1.5 * aligned_rmse(truth, full) + 0.05


def test_landmark_mds_of_a_small_swarm_is_finite():
    p, _ = _big_problem(60)
    x = central.landmark_mds(p, landmarks=8)
    assert x.shape == (p.n_nodes, 2) and np.isfinite(x).all()


def test_large_swarm_stop_rule_reaches_the_same_minimum(monkeypatch):
    """The large-swarm path (kept LDL^T, a step under 1e-4 R or a stalled window ends LM)
    ends where SuperLU run to LM_TOL does, to well under the range noise."""
    from dcl_gcs.metrics import aligned_rmse

    p, truth = _big_problem(300)
    x0 = truth + np.random.default_rng(8).normal(0, 0.05, truth.shape)
    res = central._Residuals(p, *central.close_non_neighbours(p, x0), central.HINGE_WEIGHT)
    tight = central.levenberg_marquardt(res, x0, 200)
    monkeypatch.setattr(central, "LARGE_FROM", 100)
    loose = central.levenberg_marquardt(res, x0, 200)
    assert not np.array_equal(tight, loose)
    assert float(np.max(np.abs(tight - loose))) < 1e-3 * p.radius_m
    assert aligned_rmse(truth, loose) < 1.01 * aligned_rmse(truth, tight) + 1e-6
