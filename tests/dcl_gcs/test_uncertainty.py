import numpy as np
import pytest

from dcl_gcs.error_models import Uwb
from dcl_gcs.methods import get_method
from dcl_gcs.metrics import crlb_rmse
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import SolverConfig
from dcl_gcs.trials import measured_graph, scenario_problem
from dcl_gcs.uncertainty import (
    ELLIPSE_CHI2,
    covariances,
    coverage,
    range_sigma,
    std_from_cov,
    tail_factor,
)


def test_covariance_at_the_truth_is_the_crlb():
    sc = make_scenario("random", 30, side_m=20.0, radius_m=8.0, seed=4)
    g = measured_graph(sc)
    cov = covariances(sc.truth_m, g.edge_i, g.edge_j, 0.1)
    assert cov.shape == (30, 2, 2) and np.allclose(cov, np.transpose(cov, (0, 2, 1)))
    per_robot = np.sqrt(np.mean(std_from_cov(cov) ** 2))
    assert per_robot == pytest.approx(crlb_rmse(sc.truth_m, g, 0.1), rel=1e-6)


def test_robots_outside_the_rigid_body_get_no_bound():
    sc = make_scenario("lattice", 16, radius_m=0.4, emitter="none")
    g = measured_graph(sc)
    members = np.ones(16, dtype=bool)
    members[5] = False
    cov = covariances(sc.truth_m, g.edge_i, g.edge_j, 0.01, members=members)
    assert np.isinf(cov[5]).all() and np.isfinite(cov[members]).all()


def test_two_sigma_ellipses_hold_about_95_percent_on_gaussian_noise():
    inside: list[bool] = []
    cfg = SolverConfig()
    method = get_method("central")
    for seed in range(40):
        sc = make_scenario("random", 25, side_m=20.0, radius_m=8.0, noise_std_m=0.1, seed=seed)
        p = scenario_problem(sc, method, cfg)
        res = method.solve(p, sc.truth_m, cfg, None)  # the basin of the truth
        keep = ~p.gated
        ei, ej, z = p.edge_i[keep], p.edge_j[keep], p.target_m[keep]
        sigma = range_sigma(res.estimate_m, ei, ej, z, 2 * sc.n_nodes - 3)
        w = None if res.edge_weight is None else res.edge_weight[keep]
        cov = covariances(res.estimate_m, ei, ej, sigma, w)
        inside.extend(coverage(sc.truth_m, res.estimate_m, cov))
    assert abs(ELLIPSE_CHI2 - 6.18) < 0.01
    assert 0.88 <= np.mean(inside) <= 0.99


def test_the_tail_factor_is_one_on_gaussian_ranges_and_more_on_uwb_ones():
    rng = np.random.default_rng(8)
    gauss = 0.15 * rng.standard_normal(2000)
    assert tail_factor(gauss) == pytest.approx(1.0, abs=0.05)
    true_m = rng.uniform(1.0, 9.0, 2000)
    uwb = Uwb()
    err = uwb.link_bias(true_m, rng) + uwb.report_noise(true_m, rng)
    err = err[np.isfinite(err)]
    assert tail_factor(err) > 1.15
    # gross outliers (beyond 5 robust sigmas) are the robust loss's, not the tails'
    assert tail_factor(np.concatenate([gauss, np.full(20, 3.0)])) == pytest.approx(1.0, abs=0.05)
    assert range_sigma(
        np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([0]), np.array([1]), np.array([1.0]), 0
    ) == pytest.approx(0.0)
