"""`central` run to convergence at scale (what `simulate` runs): the large-swarm LM stop
against LM_TOL alone, in the same run, with SuperLU factorizations counted (each LM step is
one; their count does not depend on the machine's load).

Run: .venv/bin/python benchmarks/bench_central.py [--robots 2000] [--reference]
(--reference also runs LM_TOL alone: many times longer.)
"""

from __future__ import annotations

import argparse
import math
import time


def main() -> None:
    import dcl_gcs.central as c
    from dcl_gcs.scenario import make_scenario
    from dcl_gcs.solver import SolverConfig
    from dcl_gcs.trials import run_trial

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=2000)
    ap.add_argument("--reference", action="store_true")
    args = ap.parse_args()
    n = args.robots
    sc = make_scenario(
        "random", n, side_m=round(math.sqrt(n), 1), radius_m=1.5, noise_std_m=0.01, seed=0
    )
    variants = [("large-swarm stop", c.LARGE_FROM)]
    if args.reference:
        variants.append(("LM_TOL alone", 10**9))
    step = c._damped_step
    for name, large_from in variants:
        calls = [0]

        def counted(*a: object, calls: list[int] = calls) -> object:
            calls[0] += 1
            return step(*a)  # type: ignore[arg-type]

        c.LARGE_FROM, c._damped_step = large_from, counted  # type: ignore[assignment]
        t0 = time.perf_counter()
        r = run_trial(sc, "central", SolverConfig())
        dt = time.perf_counter() - t0
        print(
            f"central {n:,} robots, {name}: {dt:.1f} s, {calls[0]:,} factorizations, "
            f"aligned RMSE {r.rmse_m:.4f} m"
        )
    c._damped_step = step


if __name__ == "__main__":
    main()
