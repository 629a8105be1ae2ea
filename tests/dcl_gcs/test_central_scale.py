"""`central` from LARGE_FROM robots: the kept LDL^T normal equations, the large-swarm start,
the stop rules, and the same bits whatever the BLAS threads."""

import hashlib
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
import scipy.sparse as sp

from dcl_gcs import central, mds_start, normal_equations
from dcl_gcs.graph import measure
from dcl_gcs.methods import build_problem, get_method
from dcl_gcs.metrics import aligned_rmse
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import Problem, SolverConfig

CFG = SolverConfig()


def swarm(n: int, per_m2: float = 1.0, seed: int = 1) -> tuple[Problem, np.ndarray]:
    """A random swarm of n robots (per_m2 a square metre, R 1.5 m, a UAV at a corner)."""
    sc = make_scenario(
        "random", n, side_m=math.sqrt(n / per_m2), radius_m=1.5, noise_std_m=0.01, seed=seed
    )
    return build_problem(measure(sc, True), get_method("central"), CFG, 1.5), sc.truth_m


def random_rows(n: int, m: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    i, j = rng.integers(0, n, m), rng.integers(0, n, m)
    keep = i != j
    return i[keep], j[keep]


def full_normals(n, i, j, ux, uy):
    """J (m, 2n) with rows [-ux, -uy, ux, uy] at the columns of i and j, by scipy."""
    m = i.size
    rows = np.repeat(np.arange(m), 4)
    cols = np.column_stack([2 * i, 2 * i + 1, 2 * j, 2 * j + 1]).ravel()
    vals = np.column_stack([-ux, -uy, ux, uy]).ravel()
    return sp.csr_matrix((vals, (rows, cols)), shape=(m, 2 * n))


@pytest.mark.parametrize("seed", range(3))
def test_assembled_normal_equations_are_those_of_the_jacobian(seed):
    n = 40
    i, j = random_rows(n, 150, seed)  # repeated pairs and both orders included
    rng = np.random.default_rng(seed + 10)
    ux, uy, r = rng.normal(size=(3, i.size))
    ne = normal_equations.PairNormals(n, i, j)
    data, g = ne.assemble(ux, uy, r)
    jac = full_normals(n, i, j, ux, uy)
    a = (jac.T @ jac).toarray()
    upper = sp.csc_matrix((data, ne._indices, ne._indptr), shape=a.shape).toarray()
    assert np.allclose(np.triu(a), upper, atol=1e-12)
    assert np.allclose(jac.T @ r, g, atol=1e-12)
    damp = np.full(2 * n, 0.5)
    x = ne.solve(data, damp, -g)
    assert x is not None
    assert np.allclose((a + np.diag(damp)) @ x, -g, atol=1e-9)


def test_kept_normal_equations_give_the_bits_of_new_ones():
    n = 300
    i, j = random_rows(n, 1500, 4)
    rng = np.random.default_rng(5)
    kept = normal_equations.pair_normals(n, i, j)
    data, g = kept.assemble(*rng.normal(size=(3, i.size)))
    kept.solve(data, np.ones(2 * n), -g)  # its symbolic factorization now exists
    normal_equations.keep(kept)
    ux, uy, r = rng.normal(size=(3, i.size))
    again = normal_equations.pair_normals(n, i, j)
    assert again is kept
    fresh = normal_equations.PairNormals(n, i, j)
    damp = np.full(2 * n, 0.1)
    a = again.solve(*_values(again, ux, uy, r, damp))
    b = fresh.solve(*_values(fresh, ux, uy, r, damp))
    assert a is not None and b is not None and np.array_equal(a, b)


def _values(ne, ux, uy, r, damp):
    data, g = ne.assemble(ux, uy, r)
    return data, damp, -g


def test_a_singular_system_is_refused_not_solved():
    ne = normal_equations.PairNormals(3, np.array([0]), np.array([1]))
    data, g = ne.assemble(np.array([1.0]), np.array([0.0]), np.array([1.0]))
    assert ne.solve(data, np.zeros(6), -g) is None  # robot 2 has no row and no damping


def test_the_large_swarm_start_is_not_folded_by_the_uav_edges():
    """Landmark MDS over paths through the UAV folds a big sparse swarm onto a line."""
    p, truth = swarm(2000, seed=0)
    start = mds_start.large_start(p)
    through_uav = central.landmark_mds(p)
    assert aligned_rmse(truth, start) < 0.6 * aligned_rmse(truth, through_uav)


def test_a_warm_start_whose_ranges_fit_skips_mds_and_keeps_its_frame(monkeypatch):
    p, truth = swarm(1200, per_m2=3.0)
    warm = truth + np.random.default_rng(3).normal(0, 0.02, truth.shape)

    def no_mds(_p):
        raise AssertionError("MDS-MAP computed for a settled warm start")

    monkeypatch.setattr(central, "large_start", no_mds)
    out = central.solve(p, warm, CFG, 10).estimate_m
    assert np.abs(out - warm).max() < 0.2  # moved towards the ranges, no new frame
    assert aligned_rmse(truth, out) < aligned_rmse(truth, warm)


def test_a_dense_large_swarm_converges_near_the_truth():
    p, truth = swarm(1200, per_m2=3.0, seed=2)
    start = np.random.default_rng(0).uniform(0, 20, truth.shape)
    res = central.solve(p, start, CFG, None)
    assert aligned_rmse(truth, res.estimate_m) < 0.05  # range noise 0.01 m, R 1.5 m


_CHILD = """
import hashlib, json, sys
sys.path.insert(0, {root!r})
import numpy as np
from dcl_gcs import central
from tests.dcl_gcs.test_central_scale import swarm
p, truth = swarm(1500)
start = np.random.default_rng(0).uniform(0, 40, truth.shape)
cold = central.solve(p, start, central.SolverConfig(), None).estimate_m
tick = central.solve(p, cold + 0.01, central.SolverConfig(), 10).estimate_m
print(json.dumps([hashlib.sha256(x.tobytes()).hexdigest() for x in (cold, tick)]))
"""


@pytest.mark.slow
def test_same_bits_with_one_and_two_blas_threads():
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    out = []
    for threads in ("1", "2"):
        env = dict(os.environ, OPENBLAS_NUM_THREADS=threads, OMP_NUM_THREADS=threads)
        proc = subprocess.run(
            [sys.executable, "-c", _CHILD.format(root=root)],
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
            check=True,
        )
        out.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    assert out[0] == out[1]
    assert hashlib.sha256(b"").hexdigest() not in out[0]
