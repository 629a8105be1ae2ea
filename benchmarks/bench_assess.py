"""What the service's per-tick status costs (issue 12 flags): `assess_problem` as the engine
calls it (no pair, group or refined flips), and `mark_uncertain`, at 1,000 and 10,000 robots;
from the engine's STATUS_LAZY_FROM robots also what its sliced assessment costs a tick.

Scenario: random robots in a sqrt(n) m square, R = 1.5 m, the UAV at the boundary node,
dcl-mds's problem; estimates: the truth plus 0.05 m noise ("settled") and a 1 m heap (a cold
start: flagged at once, `_crowded`). Each figure is the median of `--repeat` warm calls,
printed beside the ratio to `components` (one pass over the edges: a Python union-find
before issue 14, scipy's connected_components since) timed in the same run, so that
figures from a loaded machine compare. With --reference FILE (an older
localizability.py, e.g. `git show <commit>:dcl_gcs/localizability.py > /tmp/loc_old.py`),
the old module is timed on the same inputs, interleaved, and its output checked for equality.

    .venv/bin/python benchmarks/bench_assess.py [--robots 1000 10000] [--repeat 5]
        [--reference /tmp/loc_old.py]
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from collections.abc import Callable
from types import ModuleType

import numpy as np

from dcl_gcs import localizability
from dcl_gcs.engine import STATUS_EVERY, STATUS_LAZY_FROM
from dcl_gcs.localizability import Localizability, components, warm_up
from dcl_gcs.methods import get_method
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import Problem, SolverConfig
from dcl_gcs.staggered_status import advance_status
from dcl_gcs.trials import scenario_problem

SIGMA_M = 0.05


def median_s(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def load_reference(path: str) -> ModuleType:
    """The module at path (an older dcl_gcs/localizability.py), imported on its own."""
    spec = importlib.util.spec_from_file_location("localizability_reference", path)
    if spec is None or spec.loader is None:
        raise SystemExit(f"cannot import {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def same(a: Localizability, b: Localizability) -> bool:
    """Every field of two assessments equal."""
    return (
        a.status == b.status
        and np.array_equal(a.component, b.component)
        and a.main == b.main
        and np.array_equal(a.rigid, b.rigid)
        and np.array_equal(a.trilaterated, b.trilaterated)
        and a.sigma_m == b.sigma_m
    )


def measure(n: int, repeat: int, reference: ModuleType | None = None) -> None:
    """Print the tick's status cost at n robots, settled and heaped (and the reference's)."""
    sc = make_scenario("random", n, float(np.sqrt(n)), 1.5, SIGMA_M, "boundary", seed=0)
    p = scenario_problem(sc, get_method("dcl-mds"), SolverConfig())
    rng = np.random.default_rng(0)
    ref = median_s(lambda: components(n, p.edge_i, p.edge_j), repeat)
    std = np.full(n, SIGMA_M)  # every robot's std at the range sigma: none is uncertain
    for label, x in (
        ("settled", sc.truth_m + SIGMA_M * rng.standard_normal(sc.truth_m.shape)),
        ("heaped", rng.uniform(0.0, 1.0, sc.truth_m.shape)),
    ):

        def tick(x: np.ndarray = x, module: ModuleType = localizability) -> Localizability:
            loc = module.assess_problem(p, x, sc.emitter, SIGMA_M, refine=False, groups=False)
            return module.mark_uncertain(loc, std, SIGMA_M)

        if reference is None:
            secs = median_s(tick, repeat)
            old = ""
        else:

            def old_tick(x: np.ndarray = x, module: ModuleType = reference) -> Localizability:
                return tick(x, module)

            new_times, old_times = [], []
            for _ in range(repeat):  # interleaved: a load spike hits both
                new_times.append(median_s(tick, 1))
                old_times.append(median_s(old_tick, 1))
            secs, old_s = float(np.median(new_times)), float(np.median(old_times))
            equal = same(tick(), tick(x, reference))
            old = f"; reference {old_s * 1e3:.0f} ms (x{old_s / secs:.1f}), same output: {equal}"
        print(
            f"{n} robots, {label}: {secs * 1e3:.0f} ms ({secs / ref:.1f}x components, "
            f"{ref * 1e3:.0f} ms); {tick().counts()}{old}"
        )
        if n >= STATUS_LAZY_FROM:
            staggered(p, x, sc.emitter, repeat, secs)


def staggered(p: Problem, x: np.ndarray, uav: int | None, repeat: int, whole_s: float) -> None:
    """What the engine does from STATUS_LAZY_FROM robots instead (`staggered_status`): the
    graph's pass on one tick of STATUS_EVERY, one slice of the flip test on each other."""
    ids = tuple(range(p.n_nodes))
    slices = STATUS_EVERY - 1
    state = advance_status(None, 0, slices, p, x, ids, uav, SIGMA_M)
    graph_s = median_s(lambda: advance_status(None, 0, slices, p, x, ids, uav, SIGMA_M), repeat)

    def one_slice(k: int) -> float:
        return median_s(lambda: advance_status(state, k, slices, p, x, ids, uav, SIGMA_M), repeat)

    slice_s = [one_slice(k) for k in range(1, slices + 1)]
    worst = max(graph_s, *slice_s)
    print(
        f"  sliced over {STATUS_EVERY} ticks: graph pass {graph_s * 1e3:.0f} ms, flip slices "
        f"{min(slice_s) * 1e3:.0f}-{max(slice_s) * 1e3:.0f} ms: the worst tick pays "
        f"{worst / whole_s:.2f}x the whole assessment"
    )


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--robots", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--reference", help="an older localizability.py to time beside this one")
    args = ap.parse_args()
    warm_up()
    reference = load_reference(args.reference) if args.reference else None
    for n in args.robots:
        measure(n, args.repeat, reference)
    return 0


if __name__ == "__main__":
    sys.exit(main())
