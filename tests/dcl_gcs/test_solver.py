import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dcl_gcs import solver
from dcl_gcs.errors import ConfigError, DivergenceError
from dcl_gcs.methods import PAPER_METHODS, get_method
from dcl_gcs.reference import step_sync_loop
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import Problem, SolverConfig, iterate, step_sync
from dcl_gcs.trials import initial_estimates, run_batch, run_trial, scenario_problem


def test_vectorised_step_equals_the_pure_python_loop():
    sc = make_scenario(radius_m=0.4, noise_std_m=0.02, seed=5)
    p = scenario_problem(sc, get_method("dcl-sparse"), SolverConfig())
    x = initial_estimates(sc)
    ref = x.tolist()
    xy = x.T.copy()
    for _ in range(30):
        step_sync(xy, p)
        ref = step_sync_loop(ref, p)
    np.testing.assert_allclose(xy.T, np.array(ref), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("method", PAPER_METHODS)
@pytest.mark.parametrize("order", ["synchronous", "sequential"])
def test_every_method_converges_on_a_dense_noise_free_graph(method, order):
    sc = make_scenario(radius_m=1.5, seed=2)
    r = run_trial(
        sc, method, SolverConfig(iterations=2000 if order == "synchronous" else 600, order=order)
    )
    assert r.ale < 1e-3


@settings(max_examples=25, deadline=None)
@given(
    st.integers(0, 10_000),
    st.sampled_from(["lattice", "random"]),
    st.floats(0.15, 1.6),
    st.floats(0.0, 0.3),
    st.floats(0.05, 1.9),
    st.floats(0.0, 1.9),
)
def test_no_nan_or_inf_from_random_starts(seed, formation, radius, noise, alpha, beta):
    sc = make_scenario(formation, 16, radius_m=radius, noise_std_m=noise, seed=seed)
    for r in run_batch([sc], "dcl-sparse", SolverConfig(alpha=alpha, beta=beta, iterations=300)):
        assert r.diverged or np.isfinite(r.estimate_m).all()
        assert not r.diverged  # with gains below 2 the normalised step never diverged


def test_exploding_gains_raise_instead_of_returning_garbage():
    sc = make_scenario(radius_m=1.5, seed=0)
    p = scenario_problem(sc, get_method("baseline"), SolverConfig())
    wild = Problem(p.n_nodes, p.edge_i, p.edge_j, p.target_m, p.gain * 400, p.gated, p.radius_m)
    with pytest.raises(DivergenceError, match="lower the gains"):
        iterate(wild, initial_estimates(sc), SolverConfig(iterations=500))


@pytest.mark.parametrize(
    "kw", [{"alpha": 0}, {"alpha": 2.5}, {"beta": -0.1}, {"iterations": -1}, {"order": "random"}]
)
def test_bad_solver_config_is_a_clear_error(kw):
    with pytest.raises(ConfigError):
        SolverConfig(**kw)


def test_batched_trials_are_bit_identical_to_single_runs():
    cfg = SolverConfig(iterations=400)
    scs = [make_scenario("random", 25, radius_m=0.5, noise_std_m=0.03, seed=s) for s in range(6)]
    batched = run_batch(scs, "dcl-sparse", cfg)
    for sc, b in zip(scs, batched, strict=True):
        single = run_trial(sc, "dcl-sparse", cfg)
        assert np.array_equal(single.estimate_m, b.estimate_m)
        assert single.ale == b.ale


def test_paper_ordering_on_the_default_scenario():
    cfg = SolverConfig(iterations=2000)
    for radius in (0.4, 0.67):
        scs = [make_scenario(radius_m=radius, seed=s) for s in range(10)]
        med = {
            m: np.median([r.ale for r in run_batch(scs, m, cfg)])
            for m in ("baseline", "dcl-sparse")
        }
        assert med["dcl-sparse"] <= 0.5 * med["baseline"], (radius, med)


def test_a_tick_with_the_same_edges_reuses_their_incidence_and_keeps_its_bits():
    """The engine builds a new Problem every tick: while the topology stands, the incidence
    matrices are built once, and a solve gives the same bits as with fresh ones."""
    sc = make_scenario("lattice", 25, radius_m=0.4, noise_std_m=0.01, seed=2)
    p = scenario_problem(sc, get_method("dcl-sparse"), SolverConfig())
    moved = Problem(
        p.n_nodes, p.edge_i.copy(), p.edge_j.copy(), p.target_m * 1.01, p.gain, p.gated, p.radius_m
    )
    assert moved.incidence is p.incidence and moved.gather is p.gather  # equal endpoints
    other = Problem(p.n_nodes, p.edge_j, p.edge_i, p.target_m, p.gain, p.gated, p.radius_m)
    assert other.incidence is not p.incidence
    assert (other.incidence != -p.incidence).nnz == 0  # swapped ends: the signs flip
    x0 = initial_estimates(sc)
    shared = iterate(moved, x0, SolverConfig()).estimate_m
    solver._STRUCTURES.clear()
    fresh = iterate(moved, x0, SolverConfig()).estimate_m
    assert np.array_equal(shared, fresh)
