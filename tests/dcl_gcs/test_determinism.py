"""Every method gives the same bits for the same inputs: fresh objects, the same process
(allocation patterns differ between calls) and another process with another BLAS thread
count. Replay and sweeps rely on it."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from dcl_gcs import central
from dcl_gcs.methods import PAPER_METHODS, build_problem, get_method
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import SolverConfig
from dcl_gcs.trials import initial_estimates, measured_graph

METHODS = (*PAPER_METHODS, "central", "dcl-mds")
CFG = SolverConfig(iterations=300)


def solve_once(name, formation="random", seed=1, n=25):
    """A fresh scenario, problem and start each time: nothing shared between calls."""
    sc = make_scenario(formation, n, radius_m=0.4, noise_std_m=0.05, seed=seed)
    method = get_method(name)
    problem = build_problem(measured_graph(sc), method, CFG, sc.radius_m)
    return method.solve(problem, initial_estimates(sc), CFG, None).estimate_m


@pytest.mark.parametrize("name", METHODS)
@pytest.mark.parametrize(("formation", "seed"), [("lattice", 0), ("random", 1), ("random", 3)])
def test_twice_in_one_process_gives_the_same_bits(name, formation, seed):
    a = solve_once(name, formation, seed)
    junk = [np.empty(k) for k in (3, 17, 1001)]  # shift the heap between the calls
    b = solve_once(name, formation, seed)
    del junk
    assert np.isfinite(a).all() and np.array_equal(a, b)


def test_central_repeated_many_times_never_drifts():
    """The case that failed with scipy's MINPACK LM: the first call differed from the rest."""
    outs = [solve_once("central", "lattice", 0) for _ in range(4)]
    assert all(np.array_equal(outs[0], o) for o in outs[1:])


def test_mds_eigenvectors_are_exact_enough_and_deterministic():
    rng = np.random.default_rng(4)
    pts = rng.uniform(0, 3, (160, 2))
    sq = ((pts[:, None] - pts[None]) ** 2).sum(-1) + rng.normal(0, 0.01, (160, 160))
    sq = 0.5 * (sq + sq.T)
    b = -0.5 * (sq - sq.mean(0) - sq.mean(1)[:, None] + sq.mean())
    vals, vecs = central.top_eigenvectors(b, 2)
    ref_vals, ref_vecs = np.linalg.eigh(b)
    assert np.allclose(vals, ref_vals[::-1][:2], rtol=1e-9)
    assert np.allclose(np.abs(vecs.T @ ref_vecs[:, ::-1][:, :2]), np.eye(2), atol=1e-8)
    again = central.top_eigenvectors(b.copy(), 2)
    assert np.array_equal(vals, again[0]) and np.array_equal(vecs, again[1])


_CHILD = """
import json, sys
import numpy as np
sys.path.insert(0, {root!r})
from tests.dcl_gcs.test_determinism import METHODS, solve_once
out = {{m: solve_once(m, "random", 2, 150).tobytes().hex() for m in METHODS}}
print(json.dumps(out))
"""


def _run_child(threads: str) -> dict[str, str]:
    env = dict(os.environ, OPENBLAS_NUM_THREADS=threads, OMP_NUM_THREADS=threads)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD.format(root=root)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_blas_thread_count_does_not_change_the_bits():
    """150 robots (300 unknowns): large enough that OpenBLAS's threaded dense kernels
    would give other bits with 1 and 2 threads; none of the methods uses them."""
    one, two = _run_child("1"), _run_child("2")
    assert set(one) == set(METHODS)
    assert {m: one[m] == two[m] for m in METHODS} == dict.fromkeys(METHODS, True)
