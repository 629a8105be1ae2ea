import numpy as np
import pytest

from dcl_gcs.methods import get_method
from dcl_gcs.reliability import (
    LOCAL_PRIOR_DOF,
    datum_covariances,
    fit_datum,
    local_variance_factors,
    redundancy,
)
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import Problem, SolverConfig
from dcl_gcs.trials import measured_graph, scenario_problem
from dcl_gcs.uncertainty import (
    _fisher,
    covariances,
    coverage,
    range_sigma,
    robot_std,
    std_from_cov,
    trusted_covariances,
)


def _scenario_fim(seed: int = 3, sigma_m: float = 0.1):
    sc = make_scenario("random", 20, side_m=16.0, radius_m=7.0, seed=seed, emitter="none")
    g = measured_graph(sc)
    fim, _, _, ei, ej, u, info = _fisher(sc.truth_m, g.edge_i, g.edge_j, sigma_m, None, None)
    return sc, g, fim, ei, ej, u, info


def test_redundancy_numbers_sum_to_the_degrees_of_freedom_left():
    sc, _, fim, ei, ej, u, info = _scenario_fim()
    red = redundancy(np.linalg.pinv(fim, hermitian=True), ei, ej, u, info)
    assert np.all((red >= 0) & (red <= 1))
    # the trace of the hat matrix is the rank of the information (2n - 3 when rigid)
    rank = np.linalg.matrix_rank(fim, hermitian=True)
    assert 2 * sc.n_nodes - 6 <= rank <= 2 * sc.n_nodes - 3
    assert red.sum() == pytest.approx(ei.size - rank, rel=1e-6)


def test_local_factors_are_one_on_exact_ranges_and_grow_on_a_robot_with_bad_ones():
    ei, ej = np.array([0, 0, 1, 2]), np.array([1, 2, 2, 3])
    red = np.full(4, 0.5)
    assert np.all(local_variance_factors(4, ei, ej, np.zeros(4), red) == 1.0)
    bad = np.array([0.0, 0.0, 0.0, 25.0])  # robot 3's one range is 5 sigma off
    f = local_variance_factors(4, ei, ej, bad, red, prior_dof=6.0)
    assert f[3] == pytest.approx((6.0 + 25.0) / (6.0 + 0.5))
    assert f[2] > 1.0 and f[0] == 1.0 and f[1] == 1.0


def test_the_datum_of_all_robots_is_the_minimum_norm_gauge_and_any_gauge_gives_it():
    sc, g, fim, *_ = _scenario_fim()
    cov = np.linalg.pinv(fim, hermitian=True)
    blocks = datum_covariances(cov, sc.truth_m, np.ones(sc.n_nodes, dtype=bool))
    ref = covariances(sc.truth_m, g.edge_i, g.edge_j, 0.1)
    assert np.allclose(blocks, ref, atol=1e-12)
    # a covariance in another gauge (plus any rigid motion's variance) gives the same blocks
    rng = np.random.default_rng(1)
    c = sc.truth_m - sc.truth_m.mean(axis=0)
    gauge = np.zeros((2 * sc.n_nodes, 3))
    gauge[0::2, 0], gauge[1::2, 1] = 1.0, 1.0
    gauge[0::2, 2], gauge[1::2, 2] = -c[:, 1], c[:, 0]
    a = rng.standard_normal((3, 3))
    other = cov + gauge @ (a @ a.T) @ gauge.T
    datum = np.arange(sc.n_nodes) % 2 == 0
    assert np.allclose(
        datum_covariances(other, sc.truth_m, datum),
        datum_covariances(cov, sc.truth_m, datum),
        atol=1e-9,
    )


def _near_flex():
    """A 3 x 3 lattice of spacing 1 m (all ranges up to 1.5 m) and robot 9 at 4 m on the
    x axis, ranged by only robots 1 and 2, nearly in line with it: it can slide sideways."""
    x = np.array([[i, j] for j in range(3) for i in range(3)], dtype=float)
    x = np.vstack([x, [4.0, 1.0]])
    ei, ej = [], []
    for a in range(9):
        for b in range(a + 1, 9):
            if np.linalg.norm(x[a] - x[b]) < 1.5:
                ei.append(a)
                ej.append(b)
    ei += [1, 2]  # (1, 0) and (2, 0): both nearly on the line through robot 9 ...
    ej += [9, 9]
    x[9] = [4.0, 0.02]  # ... which sits just off it
    return x, np.array(ei), np.array(ej)


def test_a_robot_on_a_near_flex_leaves_the_datum_and_stops_inflating_the_others():
    x, ei, ej = _near_flex()
    cov = np.linalg.pinv(_fisher(x, ei, ej, 0.05, None, None)[0], hermitian=True)
    every = np.ones(10, dtype=bool)
    before = np.sqrt(np.trace(datum_covariances(cov, x, every), axis1=1, axis2=2))
    tol = 0.15  # 3 sigmas
    assert np.all(2 * before[:9] > tol)  # the minimum-norm gauge spreads robot 9's slide
    blocks, datum = fit_datum(cov, x, every, tol)
    after = np.sqrt(np.trace(blocks, axis1=1, axis2=2))
    assert not datum[9] and datum[:9].all()
    assert np.all(2 * after[:9] <= tol) and 2 * after[9] > tol


def test_local_factors_widen_a_robot_whose_own_range_is_biased():
    sc = make_scenario("random", 25, side_m=20.0, radius_m=8.0, seed=5, emitter="none")
    g = measured_graph(sc)
    rng = np.random.default_rng(5)
    z = g.range_m + 0.05 * rng.standard_normal(g.range_m.size)
    deg = np.bincount(np.r_[g.edge_i, g.edge_j], minlength=sc.n_nodes)
    k = int(np.argmin(np.where(deg >= 3, deg, 99)))  # a robot with few ranges
    mine = np.flatnonzero((g.edge_i == k) | (g.edge_j == k))
    z[mine[0]] += 0.4  # one of its ranges 8 sigma long
    x = sc.truth_m  # the estimate at the truth: the bias shows in the residuals
    plain = std_from_cov(covariances(x, g.edge_i, g.edge_j, 0.05))
    trusted = std_from_cov(
        trusted_covariances(x, g.edge_i, g.edge_j, z, 0.05, local_prior_dof=LOCAL_PRIOR_DOF)
    )
    ratio = trusted / plain
    assert ratio[k] > 1.5
    far = np.ones(sc.n_nodes, dtype=bool)
    far[g.edge_i[mine]] = far[g.edge_j[mine]] = False
    assert ratio[k] > ratio[far].max()  # more than any robot not on the biased range


@pytest.mark.slow
def test_trusted_two_sigma_ellipses_hold_90_to_98_percent_on_gaussian_noise():
    inside: list[bool] = []
    cfg = SolverConfig()
    method = get_method("central")
    for seed in range(30):
        sc = make_scenario("random", 25, side_m=20.0, radius_m=8.0, noise_std_m=0.1, seed=seed)
        p = scenario_problem(sc, method, cfg)
        res = method.solve(p, sc.truth_m, cfg, None)  # the basin of the truth
        keep = ~p.gated
        ei, ej, z = p.edge_i[keep], p.edge_j[keep], p.target_m[keep]
        sigma = range_sigma(res.estimate_m, ei, ej, z, 2 * sc.n_nodes - 3)
        w = None if res.edge_weight is None else res.edge_weight[keep]
        ok = np.ones(sc.n_nodes, dtype=bool)
        cov = trusted_covariances(res.estimate_m, ei, ej, z, sigma, w, None, ok, 0.3)
        inside.extend(coverage(sc.truth_m, res.estimate_m, cov))
    assert 0.90 <= np.mean(inside) <= 0.98


def test_by_default_trusted_covariances_are_the_minimum_norm_ones():
    sc = make_scenario("random", 25, side_m=20.0, radius_m=8.0, seed=6, emitter="none")
    g = measured_graph(sc)
    z = g.range_m + 0.05 * np.random.default_rng(6).standard_normal(g.range_m.size)
    plain = covariances(sc.truth_m, g.edge_i, g.edge_j, 0.05)
    assert np.allclose(trusted_covariances(sc.truth_m, g.edge_i, g.edge_j, z, 0.05), plain)


def test_robot_std_holds_the_datum_on_the_well_determined_robots():
    x, ei, ej = _near_flex()
    z = np.linalg.norm(x[ej] - x[ei], axis=1)
    p = Problem(10, ei, ej, z, np.ones(z.size), np.zeros(z.size, dtype=bool), 1.5)
    every = np.ones(10, dtype=bool)
    min_norm = robot_std(p, x, every, 0.05)
    std = robot_std(p, x, every, 0.05, candidates=every, tolerance_m=0.15)
    assert np.all(2 * min_norm[:9] > 0.15)
    assert np.all(2 * std[:9] <= 0.15) and 2 * std[9] > 0.15
