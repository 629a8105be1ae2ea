"""Speed of the localization kernel, measured against references in the same run.

1. A dcl-sparse iteration at 10,000 robots (mean degree ~10, plus the UAV's edges) against
   the same step written naively (2-D fancy-index gathers, `np.add.at` scatter). Target >= 5x.
2. The vectorised step against the pure-Python loop (`dcl_gcs.reference`) at 25 robots.
3. 1,000 trials of 25 robots x 2,000 iterations batched against running them one by one.
   Target: batched <= 1/10 of one by one.

    .venv/bin/python benchmarks/bench_kernel.py [--trials 1000] [--iterations 2000]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from dcl_gcs.fused_step import kernel_name
from dcl_gcs.methods import get_method
from dcl_gcs.reference import step_sync_loop
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import Problem, SolverConfig, step_sync, step_sync_numpy
from dcl_gcs.trials import initial_estimates, run_batch, run_trial, scenario_problem


def step_add_at(x: np.ndarray, p: Problem) -> np.ndarray:
    """The naive step: (n, 2) gathers and np.add.at scatters. x: (n, 2), returns new (n, 2)."""
    d = x[p.edge_j] - x[p.edge_i]
    sq = np.sum(d * d, axis=1)
    active = ~p.gated | (sq < p.radius_m**2)
    lam = np.where(active, sq - p.target_m**2, 0.0)
    curv = np.where(active, 3.0 * sq + p.target_m**2, 0.0)
    f = (p.gain * lam)[:, None] * d
    g = np.zeros_like(x)
    c = np.zeros(x.shape[0])
    np.add.at(g, p.edge_i, f)
    np.add.at(g, p.edge_j, -f)
    np.add.at(c, p.edge_i, curv)
    np.add.at(c, p.edge_j, curv)
    return x + g / (c + 1e-12)[:, None]


def best_of(fn, repeat: int = 5, number: int = 1) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return min(times)


def bench_large(n: int) -> None:
    radius = math.sqrt(10.0 / (math.pi * n))  # mean degree ~10 in the unit square
    sc = make_scenario("random", n, radius_m=radius, seed=0)
    t0 = time.perf_counter()
    p = scenario_problem(sc, get_method("dcl-sparse"), SolverConfig())
    build_s = time.perf_counter() - t0
    x = initial_estimates(sc)
    xy = x.T.copy()
    direct = int((~p.gated).sum())
    print(
        f"[1] {n} robots, R = {radius:.4f}: {direct} direct + UAV edges, {int(p.gated.sum())} S1 edges (built in {build_s:.2f} s)"
    )
    np.testing.assert_allclose(step_add_at(x, p), step_sync(x.T.copy(), p).T, rtol=1e-9, atol=1e-12)
    t_vec = best_of(lambda: step_sync(xy, p), repeat=7, number=5)
    t_add = best_of(lambda: step_add_at(x, p), repeat=7, number=2)
    ratio = t_add / t_vec
    print(
        f"    {kernel_name()} step {t_vec * 1e3:.2f} ms, np.add.at step {t_add * 1e3:.2f} ms: {ratio:.1f}x faster  [{'PASS' if ratio >= 5 else 'FAIL'} >= 5x]"
    )
    if kernel_name() == "fused":
        t_np = best_of(lambda: step_sync_numpy(xy, p), repeat=7, number=5)
        a, b = x.T.copy(), x.T.copy()
        for _ in range(20):
            step_sync(a, p)
            step_sync_numpy(b, p)
        same = np.array_equal(a.view(np.uint64), b.view(np.uint64))
        print(
            f"    the compiled step {t_vec * 1e3:.2f} ms against the numpy step {t_np * 1e3:.2f} ms: "
            f"{t_np / t_vec:.1f}x; the same bits after 20 steps: {same}"
        )


def bench_loop() -> None:
    sc = make_scenario(radius_m=0.4, seed=0)
    p = scenario_problem(sc, get_method("dcl-sparse"), SolverConfig())
    x = initial_estimates(sc)
    xy, lst = x.T.copy(), x.tolist()
    t_vec = best_of(lambda: step_sync(xy, p), repeat=7, number=200)
    t_loop = best_of(lambda: step_sync_loop(lst, p), repeat=5, number=20)
    print(
        f"[2] 25 robots: vectorised step {t_vec * 1e6:.1f} us, pure-Python loop {t_loop * 1e6:.1f} us: {t_loop / t_vec:.1f}x"
    )


def bench_batch(trials: int, iterations: int) -> None:
    cfg = SolverConfig(iterations=iterations)
    scs = [make_scenario(radius_m=0.4, noise_std_m=0.01, seed=s) for s in range(trials)]
    t0 = time.perf_counter()
    batched = run_batch(scs, "dcl-sparse", cfg)
    t_batch = time.perf_counter() - t0
    t0 = time.perf_counter()
    singles = [run_trial(s, "dcl-sparse", cfg) for s in scs]
    t_one = time.perf_counter() - t0
    same = all(
        np.array_equal(a.estimate_m, b.estimate_m) for a, b in zip(batched, singles, strict=True)
    )
    ratio = t_batch / t_one
    print(
        f"[3] {trials} trials x {iterations} iterations: batched {t_batch:.1f} s, one by one {t_one:.1f} s: "
        f"{ratio:.3f} of the time ({1 / ratio:.1f}x)  [{'PASS' if ratio <= 0.1 else 'FAIL'} <= 0.1]; "
        f"bit-identical: {same}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--robots", type=int, default=10_000)
    ap.add_argument("--trials", type=int, default=1000)
    ap.add_argument("--iterations", type=int, default=2000)
    args = ap.parse_args()
    bench_large(args.robots)
    bench_loop()
    bench_batch(args.trials, args.iterations)


if __name__ == "__main__":
    main()
