"""The compiled kernel step gives the numpy step's bits: every method's problem, gates open
and shut, from near and far starts, over many iterations."""

from dataclasses import replace

import numpy as np
import pytest

from dcl_gcs.fused_step import fused_kernel
from dcl_gcs.methods import get_method
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import Problem, SolverConfig, step_sync, step_sync_numpy
from dcl_gcs.trials import scenario_problem

pytestmark = pytest.mark.skipif(fused_kernel() is None, reason="numba is not installed")


def _same_steps(p: Problem, x0: np.ndarray, steps: int) -> None:
    a = x0.T.copy()
    b = x0.T.copy()
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(steps):
            step_sync_numpy(a, p)
            step_sync(b, p)
            assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), f"step {k + 1}"


@pytest.mark.parametrize("method", ["baseline", "emitter", "s1", "dcl-sparse"])
@pytest.mark.parametrize("start", ["truth", "random", "far"])
def test_every_paper_method_gives_the_same_bits(method: str, start: str) -> None:
    sc = make_scenario("random", 120, 6.0, 1.2, 0.02, "boundary", seed=5)
    p = scenario_problem(sc, get_method(method), SolverConfig())
    rng = np.random.default_rng(1)
    x0 = {
        "truth": sc.truth_m + 0.01 * rng.standard_normal(sc.truth_m.shape),
        "random": rng.uniform(0.0, 6.0, sc.truth_m.shape),
        "far": rng.uniform(-1e3, 1e3, sc.truth_m.shape),  # huge steps, gates shut
    }[start]
    _same_steps(p, x0, 60)


def test_scattered_gates_and_an_isolated_node() -> None:
    """Gated edges that are not a tail take the other branch; a node without edges divides
    by the curvature floor only."""
    rng = np.random.default_rng(2)
    n, m = 40, 150
    i = rng.integers(0, n - 1, m)
    j = (i + 1 + rng.integers(0, n - 2, m)) % (n - 1)
    keep = i != j
    i, j = np.minimum(i[keep], j[keep]), np.maximum(i[keep], j[keep])
    gated = rng.random(i.size) < 0.4
    p = Problem(
        n_nodes=n,
        edge_i=i.astype(np.int64),
        edge_j=j.astype(np.int64),
        target_m=rng.uniform(0.1, 2.0, i.size),
        gain=np.where(gated, 0.5, 0.4),
        gated=gated,
        radius_m=1.0,
        curvature_floor_m2=1e-12,
    )
    assert p.gated_from == -1 and p.any_gated
    _same_steps(p, rng.uniform(0.0, 3.0, (n, 2)), 80)
    _same_steps(replace(p, gated=np.zeros_like(gated)), rng.uniform(0.0, 3.0, (n, 2)), 20)


def test_the_numpy_step_can_be_forced() -> None:
    """DCL_GCS_KERNEL=numpy: the numpy step, and recordings say so."""
    import os
    import subprocess
    import sys

    code = "from dcl_gcs.fused_step import fused_kernel, kernel_name; print(kernel_name(), fused_kernel())"
    env = {**os.environ, "DCL_GCS_KERNEL": "numpy"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.split() == ["numpy", "None"], out.stderr
