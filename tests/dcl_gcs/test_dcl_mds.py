from typing import Any

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import shortest_path

from dcl_gcs import dcl_mds, dcl_mds_dv, dcl_mds_regions
from dcl_gcs.engine import EngineConfig, Localizer
from dcl_gcs.errors import ConfigError
from dcl_gcs.methods import build_problem, get_method
from dcl_gcs.metrics import ale, aligned_rmse, crlb_rmse
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import Problem, SolverConfig
from dcl_gcs.trials import initial_estimates, measured_graph, run_trial
from tests.dcl_gcs.driving import drive

CFG = SolverConfig()


def problem_of(sc):
    return build_problem(measured_graph(sc), get_method("dcl-mds"), CFG, sc.radius_m)


def test_dense_noise_free_graph_converges_to_the_truth():
    sc = make_scenario("random", 16, radius_m=1.5, seed=4)
    res = run_trial(sc, "dcl-mds", CFG)
    assert res.ale < 1e-6 and res.rmse_m < 1e-8


def test_same_inputs_give_bit_identical_estimates():
    sc = make_scenario(radius_m=0.4, noise_std_m=0.05, seed=2)
    x0 = initial_estimates(sc)
    a = dcl_mds.solve(problem_of(sc), x0, CFG, 300).estimate_m
    b = dcl_mds.solve(problem_of(sc), x0.copy(), CFG, 300).estimate_m
    assert np.array_equal(a, b)


@pytest.mark.parametrize("seed", range(4))
def test_random_and_degenerate_starts_give_finite_estimates(seed):
    sc = make_scenario("random", 25, radius_m=0.4, noise_std_m=0.1, seed=seed)
    p = problem_of(sc)
    rng = np.random.default_rng(seed)
    for x0 in (rng.normal(0, 100, (25, 2)), np.zeros((25, 2)), np.full((25, 2), np.nan)):
        est = dcl_mds.solve(p, x0, SolverConfig(alpha=1.0), 200).estimate_m
        assert np.isfinite(est).all()


def test_the_topology_finds_the_uav_and_the_hinge_pairs():
    sc = make_scenario(radius_m=0.4, seed=0)
    top = dcl_mds.topology(problem_of(sc))
    assert top.uav == sc.emitter
    d = np.linalg.norm(sc.truth_m[top.hinge_i] - sc.truth_m[top.hinge_j], axis=1)
    assert top.hinge_i.size > 0 and (d > sc.radius_m).all()  # 2-hop non-neighbours only


def test_a_step_pushes_apart_only_hinge_pairs_closer_than_r():
    sc = make_scenario(radius_m=0.4, seed=0)
    top = dcl_mds.topology(problem_of(sc))
    a, b = int(top.hinge_i[0]), int(top.hinge_j[0])
    x = sc.truth_m.copy()
    x[b] = x[a] + [0.05, 0.0]  # a fold: b estimated 5 cm from a non-neighbour
    moved = dcl_mds.step(top, x.T.copy(), 0.5).T
    assert np.linalg.norm(moved[b] - moved[a]) > 0.05
    exact = dcl_mds.step(top, sc.truth_m.T.copy(), 0.5).T  # the truth is a fixed point
    assert np.abs(exact - sc.truth_m).max() < 1e-12


def test_a_robot_update_uses_only_its_two_hop_neighbourhood():
    """Distributed for real: moving a robot more than two hops away changes nothing."""
    sc = make_scenario(radius_m=0.4, seed=0)
    top = dcl_mds.topology(problem_of(sc))
    rng = np.random.default_rng(1)
    x = sc.truth_m + rng.normal(0, 0.05, sc.truth_m.shape)
    hop = shortest_path(top.ground_adj, unweighted=True)
    robot = next(i for i in range(sc.n_nodes) if i != top.uav and (hop[i] > 2).any())
    far = int(np.flatnonzero((hop[robot] > 2) & (np.arange(sc.n_nodes) != top.uav))[0])
    y = x.copy()
    y[far] += [3.0, -2.0]
    a = dcl_mds.step(top, x.T.copy(), 0.5).T[robot]
    b = dcl_mds.step(top, y.T.copy(), 0.5).T[robot]
    assert np.array_equal(a, b)


def test_flood_distances_match_shortest_paths():
    sc = make_scenario("random", 30, radius_m=0.35, seed=3)
    top = dcl_mds.topology(problem_of(sc))
    d, rounds = dcl_mds_dv.flood_distances(top, [0, 7])
    adj = sp.csr_matrix((top.ground_z, (top.ground_i, top.ground_j)), shape=(30, 30))
    ref = shortest_path(adj, directed=False, indices=[0, 7]).T
    assert np.allclose(d, ref, rtol=1e-12) and 1 < rounds < 30


def test_flip_repair_restores_a_mirrored_robot():
    sc = make_scenario(radius_m=0.4, seed=0)
    top = dcl_mds.topology(problem_of(sc))
    x = sc.truth_m.copy()
    robot = 4  # a boundary robot away from the UAV
    assert top.uav is not None
    uav = top.uav
    nb = top.ground_adj[robot].indices
    c = x[nb].mean(axis=0)
    x[robot] = dcl_mds._reflect(x[[robot]], x[[uav]], (c - x[uav])[None, :])[0]
    assert np.linalg.norm(x[robot] - sc.truth_m[robot]) > 0.05
    fixed, flips = dcl_mds.flip_repair(top, x)
    assert flips >= 1 and np.linalg.norm(fixed[robot] - sc.truth_m[robot]) < 1e-9


def test_wrong_start_shape_is_a_config_error():
    sc = make_scenario(radius_m=0.4, seed=0)
    with pytest.raises(ConfigError, match="start estimate"):
        dcl_mds.solve(problem_of(sc), np.zeros((3, 2)), CFG, 10)


def test_warm_start_through_the_localizer_converges_and_keeps_its_frame():
    sc = make_scenario(radius_m=0.4, noise_std_m=0.02, seed=5)
    eng = Localizer(EngineConfig(method="dcl-mds", radius_m=0.4))
    est = drive(eng, sc, ticks=60)
    truth = sc.truth_m[[r - 1 for r in est.robot_ids]]
    ref = run_trial(sc, "central", CFG).ale
    assert ale(truth, est.position_m) <= 1.05 * ref
    again = drive(eng, sc, ticks=1)
    assert np.abs(again.position_m - est.position_m).max() < 1e-3  # the warm start is kept


def test_targets_on_a_few_seeds():
    """The issue's targets, quickly (the benchmark runs them on 20 seeds)."""
    short = SolverConfig(iterations=1000)
    new0, base0, new, ref, rmse, bound = [], [], [], [], [], []
    for seed in range(3):
        sc0 = make_scenario(radius_m=0.4, seed=seed)
        new0.append(run_trial(sc0, "dcl-mds", short).ale)
        base0.append(run_trial(sc0, "baseline", short).ale)
        sc = make_scenario(radius_m=0.4, noise_std_m=0.05, seed=seed)
        new.append(run_trial(sc, "dcl-mds", short).ale)
        ref.append(run_trial(sc, "central", CFG).ale)
        dense = make_scenario(radius_m=1.5, noise_std_m=0.05, seed=seed)
        rmse.append(run_trial(dense, "dcl-mds", short).rmse_m)
        bound.append(crlb_rmse(dense.truth_m, measured_graph(dense), 0.05))
    assert np.median(new0) <= 0.05 * np.median(base0)
    assert np.median(new) <= 1.25 * np.median(ref)
    assert np.median(rmse) <= 1.2 * np.median(bound)


def _issue12_scenario(seed, errors=None):
    """bench_robust's formation: 25 random robots in a 20 m square, R = 8 m."""
    noise = 0.0 if errors is not None else 0.15
    return make_scenario("random", 25, 20.0, 8.0, noise, "boundary", seed=seed, errors=errors)


@pytest.mark.slow
def test_a_fold_the_dv_start_falls_into_is_left_by_the_restarts():
    # seed 0: from the DV start alone dcl-mds ended 6.1 m RMSE off (central 0.37 m)
    sc = _issue12_scenario(0)
    p = problem_of(sc)
    top = dcl_mds.topology(p)
    first = dcl_mds._refine(
        top, p, dcl_mds_regions.start_point(top, initial_estimates(sc)), 2000, CFG, False
    )
    assert dcl_mds.inconsistent(top, first)
    res = dcl_mds.solve(p, initial_estimates(sc), CFG)
    central = run_trial(sc, "central", CFG)
    assert ale(sc.truth_m, res.estimate_m) <= 1.02 * central.ale
    assert not dcl_mds.inconsistent(top, res.estimate_m)


def test_a_consistent_fit_is_not_restarted():
    sc = make_scenario("random", 16, radius_m=1.5, noise_std_m=0.01, seed=4)
    p = problem_of(sc)
    top = dcl_mds.topology(p)
    res = dcl_mds.solve(p, initial_estimates(sc), CFG)
    assert not dcl_mds.inconsistent(top, res.estimate_m)
    assert aligned_rmse(sc.truth_m, res.estimate_m) < 0.02


def test_circle_starts_keep_each_robots_uav_range_and_are_reproducible():
    sc = make_scenario("random", 25, radius_m=0.5, noise_std_m=0.0, seed=3)
    top = dcl_mds.topology(problem_of(sc))
    a, b = dcl_mds.circle_start(top, 1), dcl_mds.circle_start(top, 1)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, dcl_mds.circle_start(top, 2))
    d_uav = np.linalg.norm(sc.truth_m - sc.truth_m[top.uav], axis=1)
    assert np.allclose(np.linalg.norm(a - a[top.uav], axis=1), d_uav, atol=1e-9)


def test_on_heavy_tailed_errors_the_robust_scale_matches_centrals_fit():
    # suite formation 15 (25 robots, R at the GGR threshold, uwb errors): the RMS-floored
    # scale left dcl-mds at 1.04x central's ALE
    from dcl_gcs.error_models import Uwb
    from dcl_gcs.scenario import ggr_threshold

    sc = make_scenario("random", 25, 20.0, ggr_threshold(25, 20.0), 0.0, seed=15, errors=Uwb())
    mds = run_trial(sc, "dcl-mds", CFG)
    central = run_trial(sc, "central", CFG)
    assert mds.ale <= 1.001 * central.ale


def test_a_ticks_chunks_share_its_topology_and_dv_start_with_the_same_bits(monkeypatch):
    """An engine tick solves one Problem in chunks: the second chunk reuses the first's
    topology and DV start, and the estimates are the bits of recomputing them."""
    from dcl_gcs import dcl_mds
    from dcl_gcs.engine import EngineConfig, Localizer
    from dcl_gcs.events import RangeReport
    from dcl_gcs.graph import measure
    from dcl_gcs.scenario import make_scenario

    sc = make_scenario("random", 60, radius_m=0.3, noise_std_m=0.01, seed=4)
    g = measure(sc, True)

    def ticks() -> np.ndarray:
        loc = Localizer(EngineConfig(method="dcl-mds", radius_m=0.3, seed=0))
        assert sc.emitter is not None
        loc.add_robot(sc.emitter + 1, is_uav=True)
        for k in range(3):
            loc.add_ranges(
                [
                    RangeReport(k, int(a) + 1, int(b) + 1, float(z), 0.01)
                    for a, b, z in zip(g.edge_i, g.edge_j, g.range_m, strict=True)
                ]
            )
            est, _ = loc.run_tick(20, k, 5)  # four chunks a tick
        return est.position_m

    shared = ticks()
    calls: list[int] = []
    fresh = dcl_mds.topology

    def counted(p: Problem) -> Any:
        calls.append(1)
        return fresh(p)

    monkeypatch.setattr(dcl_mds, "_topology_of", counted)
    assert np.array_equal(ticks(), shared)
    assert len(calls) >= 4  # the patched path really ran, once per chunk


def _settled_swarm(seed=4):
    sc = make_scenario("random", 80, radius_m=0.3, noise_std_m=0.01, seed=seed)
    p = problem_of(sc)
    return sc, p, dcl_mds.topology(p)


def test_a_settled_warm_start_runs_no_floods(monkeypatch):
    sc, p, top = _settled_swarm()
    assert not dcl_mds_regions.unsettled(top, sc.truth_m).any()

    def no_floods(*_):
        raise AssertionError("a settled start flooded")

    monkeypatch.setattr(dcl_mds_dv, "flood_distances", no_floods)
    monkeypatch.setattr(dcl_mds_dv, "flood_paths", no_floods)
    assert np.array_equal(dcl_mds_regions.start_point(top, sc.truth_m), sc.truth_m)
    dcl_mds.solve(p, sc.truth_m, CFG, 10)


def test_a_robot_off_a_settled_swarm_restarts_alone_from_the_dv_start():
    """A robot that joins (or folds in) a settled swarm: only its region (it and its
    ground neighbours) may take the DV start; the rest keep their bits and frame."""
    sc, p, top = _settled_swarm()
    x0 = sc.truth_m.copy()
    robot = 11
    x0[robot] = [5.0, -4.0]  # a new robot's random start, far off
    bad = dcl_mds_regions.unsettled(top, x0)
    assert bad[robot] and bad.mean() < dcl_mds_regions.REGIONAL_FRACTION
    x = dcl_mds_regions.start_point(top, x0)
    region = bad.copy()
    region[top.ground_adj[np.flatnonzero(bad)].indices] = True
    assert np.array_equal(x[~region], x0[~region])
    assert np.linalg.norm(x[robot] - sc.truth_m[robot]) < sc.radius_m  # near its place
    est = dcl_mds.solve(p, x0, CFG, 200).estimate_m
    assert np.linalg.norm(est[robot] - sc.truth_m[robot]) < 0.05


def test_a_step_over_the_near_hinge_pairs_gives_the_same_bits():
    sc, _, top = _settled_swarm()
    rng = np.random.default_rng(2)
    xy = (sc.truth_m + rng.normal(0, 0.05, sc.truth_m.shape)).T.copy()
    near = dcl_mds.near_hinges(top, xy, 1.5 * top.radius_m)
    assert 0 < near.size < top.hinge_i.size
    full = dcl_mds.step(top, xy.copy(), 0.5)
    assert np.array_equal(dcl_mds.step(top, xy.copy(), 0.5, None, near), full)


def test_flood_rounds_are_the_bellman_ford_rounds():
    sc = make_scenario("random", 120, radius_m=0.16, seed=5)
    top = dcl_mds.topology(problem_of(sc))
    d, rounds = dcl_mds_dv.flood_distances(top, [0, 9])
    # the robots' rounds: relax every arc until nothing changes
    ref = np.full_like(d, np.inf)
    ref[[0, 9], [0, 1]] = 0.0
    src = np.concatenate([top.ground_i, top.ground_j])
    dst = np.concatenate([top.ground_j, top.ground_i])
    w = np.concatenate([top.ground_z, top.ground_z])[:, None]
    count = 0
    while True:
        count += 1
        new = ref.copy()
        np.minimum.at(new, dst, ref[src] + w)
        if np.array_equal(new, ref):
            break
        ref = new
    assert np.array_equal(d, ref) and rounds == count


@pytest.mark.slow
def test_momentum_reaches_the_same_fit_in_fewer_iterations_on_a_large_swarm(monkeypatch):
    from dcl_gcs.scenario import ggr_threshold

    n = dcl_mds.MOMENTUM_MIN_NODES
    side = float(np.sqrt(n * 4.0))  # bench_formations' scale density
    sc = make_scenario("random", n, side, ggr_threshold(n, side), 0.05, "boundary", seed=n)
    p = problem_of(sc)
    short = SolverConfig(iterations=200)
    fast = aligned_rmse(sc.truth_m, dcl_mds.solve(p, initial_estimates(sc), short).estimate_m)
    monkeypatch.setattr(dcl_mds, "MOMENTUM", 0.0)
    slow = aligned_rmse(sc.truth_m, dcl_mds.solve(p, initial_estimates(sc), short).estimate_m)
    long = aligned_rmse(sc.truth_m, dcl_mds.solve(p, initial_estimates(sc), CFG).estimate_m)
    assert fast < 0.8 * slow
    assert fast <= 1.05 * long  # the plain method's converged fit, in a tenth of its budget
