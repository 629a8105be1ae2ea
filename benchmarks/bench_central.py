"""`central` run to convergence at scale (what `simulate` runs), with its linear solves counted
(each LM evaluation is one; their count does not depend on the machine's load).

From LARGE_FROM robots each step refactorizes a kept LDL^T (`dcl_gcs.normal_equations`);
--reference runs the same solve, in the same process, with a fresh SuperLU factorization of
the normal equations per step instead (what every step cost before), and prints the ratio.

--ticks N also times central's share of N live ticks at --tick-robots (default 10,000): two
warm-started solves of 10 evaluations each (`run_tick(20, chunk=10)`), every edge re-measured
with new noise each tick (same topology), from the estimate after one cold tick and from a
converged one (the truth plus 2 cm).

Run: .venv/bin/python benchmarks/bench_central.py [--robots 2000] [--seeds 0] [--reference]
     [--ticks 3 --tick-robots 10000]
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from typing import Any
from unittest.mock import patch


def _counting(fn: Callable[..., Any], calls: list[int]) -> Callable[..., Any]:
    def counted(*a: Any) -> Any:
        calls[0] += 1
        return fn(*a)

    return counted


def main() -> None:
    import numpy as np

    import dcl_gcs.central as c
    from dcl_gcs import normal_equations
    from dcl_gcs.metrics import align_rigid
    from dcl_gcs.scenario import make_scenario
    from dcl_gcs.solver import SolverConfig
    from dcl_gcs.trials import run_trial

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=2000)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--reference", action="store_true")
    ap.add_argument("--ticks", type=int, default=0)
    ap.add_argument("--tick-robots", type=int, default=10_000)
    args = ap.parse_args()
    if args.ticks:
        ticks(args.tick_robots, args.ticks)
        if not args.reference and args.seeds == [0] and args.robots == 2000:
            return
    n = args.robots
    ldl, superlu = normal_equations.PairNormals.solve, c._damped_step
    variants: list[tuple[str, type[c._LdlSystem] | type[c._SuperLuSystem]]]
    variants = [("LDL^T kept", c._LdlSystem)]
    if args.reference:
        variants.append(("SuperLU per step", c._SuperLuSystem))
    for seed in args.seeds:
        sc = make_scenario(
            "random", n, side_m=round(math.sqrt(n), 1), radius_m=1.5, noise_std_m=0.01, seed=seed
        )
        times: list[float] = []
        for name, system in variants:
            calls = [0]
            with (
                patch.object(normal_equations.PairNormals, "solve", _counting(ldl, calls)),
                patch.object(c, "_damped_step", _counting(superlu, calls)),
                patch.object(c, "_LdlSystem", system),
            ):
                t0 = time.perf_counter()
                r = run_trial(sc, "central", SolverConfig())
                times.append(time.perf_counter() - t0)
            err = np.linalg.norm(align_rigid(sc.truth_m, r.estimate_m) - sc.truth_m, axis=1)
            print(
                f"central {n:,} robots seed {seed}, {name}: {times[-1]:.1f} s, "
                f"{calls[0]:,} factorizations, aligned RMSE {r.rmse_m:.3f} m, "
                f"median error {float(np.median(err)):.3f} m"
            )
        if len(times) == 2:
            print(f"  SuperLU per step / LDL^T kept: x{times[1] / times[0]:.2f}")


def ticks(n: int, count: int) -> None:
    """Print the median time of central's share of a live tick at n robots."""
    import numpy as np

    from dcl_gcs import central
    from dcl_gcs.graph import RangeGraph, measure
    from dcl_gcs.methods import build_problem, get_method
    from dcl_gcs.scenario import make_scenario
    from dcl_gcs.solver import Problem, SolverConfig

    sc = make_scenario("random", n, side_m=math.sqrt(n), radius_m=1.5, noise_std_m=0.01, seed=1)
    g = measure(sc, True)
    rng = np.random.default_rng(0)
    cfg = SolverConfig(iterations=10)

    def problem() -> Problem:
        z = np.abs(g.range_m + rng.normal(0, 0.01, g.n_edges))
        again = RangeGraph(g.n_nodes, g.edge_i, g.edge_j, z, g.via_emitter)
        return build_problem(again, get_method("central"), cfg, 1.5)

    def tick(x: np.ndarray) -> tuple[np.ndarray, float]:
        p = problem()
        t0 = time.perf_counter()
        for _ in range(2):
            x = central.solve(p, x, cfg, 10).estimate_m
        return x, time.perf_counter() - t0

    cold, first = tick(np.random.default_rng(1).uniform(0, math.sqrt(n), (sc.n_nodes, 2)))
    warm = sc.truth_m + np.random.default_rng(2).normal(0, 0.02, sc.truth_m.shape)
    for name, x in (("after one cold tick", cold), ("converged", warm)):
        spent = []
        for _ in range(count):
            x, dt = tick(x)
            spent.append(dt)
        print(
            f"central tick share {n:,} robots, {name}: median {1e3 * float(np.median(spent)):.0f} ms "
            f"over {count} ticks (the cold tick itself {first:.2f} s)"
        )


if __name__ == "__main__":
    main()
