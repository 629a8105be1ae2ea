"""An engine tick at scale: the S1 plan kept while the topology stands, against a rebuild.

A random formation (mean degree about 7 plus the UAV's edges) is fed once to a `Localizer`;
then each tick re-measures every edge (new noise, same topology, as a steady swarm does)
with `add_ranges` and runs `run_tick` (20 iterations in chunks of 10). In the same run the
reference tick rebuilds the S1 edges from scratch every tick, as the engine did before
`S1Cache`. Also timed: `graph()` (the edge store to arrays) and the batch `add_ranges`.

Run: .venv/bin/python benchmarks/bench_engine_tick.py [--robots 1000 5000 10000] [--ticks 5]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np


def bench(n: int, ticks: int, method: str) -> dict[str, Any]:
    from dcl_gcs.engine import EngineConfig, Localizer
    from dcl_gcs.events import RangeReport
    from dcl_gcs.graph import S1Cache, measure
    from dcl_gcs.scenario import make_scenario

    side = math.sqrt(n / 1.0)  # one robot per m^2
    sc = make_scenario("random", n, side_m=side, radius_m=1.5, noise_std_m=0.01, seed=1)
    g = measure(sc, True)
    rng = np.random.default_rng(0)
    ids = np.arange(n) + 1000

    def reports(t_ns: int) -> list[RangeReport]:
        z = np.abs(g.range_m + rng.normal(0, 0.01, g.n_edges))
        return [
            RangeReport(t_ns, a, b, r, 0.01)
            for a, b, r in zip(
                ids[g.edge_i].tolist(), ids[g.edge_j].tolist(), z.tolist(), strict=True
            )
        ]

    out: dict[str, Any] = {"robots": n, "edges": g.n_edges, "method": method}
    for mode in ("kept", "rebuilt"):
        loc = Localizer(EngineConfig(method=method, radius_m=1.5, init_span_m=side, seed=0))
        loc.add_robot(int(ids[sc.emitter]), is_uav=True)
        tick_s, add_s, graph_s = [], [], []
        for k in range(ticks + 1):
            t_ns = k * 100_000_000
            reps = reports(t_ns)
            t0 = time.perf_counter()
            loc.add_ranges(reps)
            loc.expire(t_ns)  # lands the reports in the edge store
            t1 = time.perf_counter()
            loc.graph()
            t2 = time.perf_counter()
            if mode == "rebuilt":
                loc._s1 = S1Cache()  # the reference: no plan kept
            t3 = time.perf_counter()
            loc.run_tick(20, t_ns, chunk=10)
            t4 = time.perf_counter()
            if k:  # the first tick makes the plan in both modes
                add_s.append(t1 - t0)
                graph_s.append(t2 - t1)
                tick_s.append(t4 - t3)
        out[f"{mode}_tick_ms"] = 1e3 * float(np.median(tick_s))
        out["add_ranges_ms"] = 1e3 * float(np.median(add_s))
        out["graph_ms"] = 1e3 * float(np.median(graph_s))
    out["rebuilt_over_kept"] = out["rebuilt_tick_ms"] / out["kept_tick_ms"]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, nargs="+", default=[1000, 5000, 10000])
    ap.add_argument("--ticks", type=int, default=5)
    ap.add_argument("--method", default="dcl-sparse")
    args = ap.parse_args()
    rows = []
    for n in args.robots:
        r = bench(n, args.ticks, args.method)
        rows.append(r)
        print(
            f"{args.method} {n:>6,} robots {r['edges']:>7,} edges: tick {r['kept_tick_ms']:7.1f} ms "
            f"with the S1 plan kept, {r['rebuilt_tick_ms']:7.1f} ms rebuilt "
            f"(x{r['rebuilt_over_kept']:.2f}); add_ranges {r['add_ranges_ms']:.1f} ms, "
            f"graph() {r['graph_ms']:.1f} ms"
        )
    res = Path(__file__).parent / "results"
    res.mkdir(exist_ok=True)
    (res / f"bench_engine_tick_{args.method}.json").write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
