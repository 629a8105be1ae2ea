"""What the service's per-tick status costs (issue 12 flags): `assess_problem` as the engine
calls it (no pair, group or refined flips), and `mark_uncertain`, at 1,000 and 10,000 robots.

Scenario: random robots in a sqrt(n) m square, R = 1.5 m, the UAV at the boundary node,
dcl-mds's problem; estimates: the truth plus 0.05 m noise ("settled") and a 1 m heap (a cold
start: flagged at once, `_crowded`). Each figure is the median of `--repeat` warm calls,
printed beside the ratio to `components` (one union-find pass over the edges) timed in the
same run, so that figures from a loaded machine compare.

    .venv/bin/python benchmarks/bench_assess.py [--robots 1000 10000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable

import numpy as np

from dcl_gcs.localizability import (
    Localizability,
    assess_problem,
    components,
    mark_uncertain,
    warm_up,
)
from dcl_gcs.methods import get_method
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import SolverConfig
from dcl_gcs.trials import scenario_problem

SIGMA_M = 0.05


def median_s(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def measure(n: int, repeat: int) -> None:
    """Print the tick's status cost at n robots, settled and heaped."""
    sc = make_scenario("random", n, float(np.sqrt(n)), 1.5, SIGMA_M, "boundary", seed=0)
    p = scenario_problem(sc, get_method("dcl-mds"), SolverConfig())
    rng = np.random.default_rng(0)
    ref = median_s(lambda: components(n, p.edge_i, p.edge_j), repeat)
    std = np.full(n, SIGMA_M)  # every robot's std at the range sigma: none is uncertain
    for label, x in (
        ("settled", sc.truth_m + SIGMA_M * rng.standard_normal(sc.truth_m.shape)),
        ("heaped", rng.uniform(0.0, 1.0, sc.truth_m.shape)),
    ):

        def tick(x: np.ndarray = x) -> Localizability:
            loc = assess_problem(p, x, sc.emitter, SIGMA_M, refine=False, groups=False)
            return mark_uncertain(loc, std, SIGMA_M)

        secs = median_s(tick, repeat)
        print(
            f"{n} robots, {label}: {secs * 1e3:.0f} ms ({secs / ref:.1f}x components, "
            f"{ref * 1e3:.0f} ms); {tick().counts()}"
        )


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--robots", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    warm_up()
    for n in args.robots:
        measure(n, args.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
