import numpy as np
import pytest

from dcl_gcs import central, dcl_mds
from dcl_gcs.errors import ConfigError
from dcl_gcs.methods import get_method
from dcl_gcs.metrics import aligned_rmse
from dcl_gcs.robust import rho, robust_sigma, weights
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import Problem, SolverConfig
from dcl_gcs.trials import run_trial, scenario_problem


def test_weights_and_losses():
    r = np.array([0.0, 0.1, 1.0, 10.0])
    assert np.array_equal(weights(r, "plain", 0.1), np.ones(4))
    for loss in ("huber", "soft_l1", "cauchy"):
        w = weights(r, loss, 0.1)
        assert w[0] == 1.0 and np.all(np.diff(w) <= 0) and w[-1] < 0.1
        assert rho(np.array([1e-4]), loss, 0.1)[0] == pytest.approx(0.5e-8, rel=1e-3)
    sample = np.random.default_rng(0).normal(0.0, 0.2, 100_000)
    assert robust_sigma(sample) == pytest.approx(0.2, rel=0.02)


def test_a_recorded_config_without_loss_is_plain():
    assert SolverConfig().loss == "soft_l1"
    assert SolverConfig.from_dict({"alpha": 0.5, "iterations": 20}).loss == "plain"
    assert SolverConfig.from_dict({"loss": "huber"}).loss == "huber"
    with pytest.raises(ConfigError, match="loss"):
        SolverConfig(loss="l0")


@pytest.mark.parametrize("method", ["central", "dcl-mds"])
def test_robust_and_plain_agree_on_clean_data(method):
    for seed in (1, 3, 4):  # seeds where both converge (0 and 5 fold either way)
        clean = make_scenario("random", 25, side_m=20.0, radius_m=8.0, seed=seed)
        noisy = make_scenario("random", 25, side_m=20.0, radius_m=8.0, noise_std_m=0.1, seed=seed)
        cfg = SolverConfig(iterations=2000)
        plain = SolverConfig(iterations=2000, loss="plain")
        assert run_trial(clean, method, cfg).rmse_m < 1e-4
        assert run_trial(clean, method, plain).rmse_m < 1e-4
        a, b = run_trial(noisy, method, cfg).rmse_m, run_trial(noisy, method, plain).rmse_m
        assert a == pytest.approx(b, rel=0.1)


@pytest.mark.parametrize("solve", [central.solve, dcl_mds.solve])
def test_a_gross_outlier_is_down_weighted(solve):
    sc = make_scenario("lattice", 25, radius_m=0.4, noise_std_m=0.01, seed=1)
    p = scenario_problem(sc, get_method("dcl-mds"), SolverConfig())
    assert p.emitter_edge is not None  # the scenario has an emitter
    bad = int(np.flatnonzero(~p.gated & ~p.emitter_edge)[10])
    target = p.target_m.copy()
    target[bad] += 0.2  # an NLOS range: 20 sigmas long
    q = Problem(p.n_nodes, p.edge_i, p.edge_j, target, p.gain, p.gated, p.radius_m, p.emitter_edge)
    robust = solve(q, sc.truth_m, SolverConfig(iterations=500), None)
    plain = solve(q, sc.truth_m, SolverConfig(iterations=500, loss="plain"), None)
    assert plain.edge_weight is None and robust.edge_weight is not None
    w = robust.edge_weight
    assert w[bad] < 0.2 and np.median(w[~q.gated]) > 0.8 and np.all(w[q.gated] == 1.0)
    assert aligned_rmse(sc.truth_m, robust.estimate_m) < aligned_rmse(sc.truth_m, plain.estimate_m)
