"""An engine tick at scale: the S1 plan kept while the topology stands, against a rebuild.

A random formation (mean degree about 7 plus the UAV's edges) is fed once to a `Localizer`;
then each tick re-measures every edge (new noise, same topology, as a steady swarm does)
with `add_ranges` and runs `run_tick` (20 iterations in chunks of 10). In the same run the
reference tick rebuilds the S1 edges from scratch every tick, as the engine did before
`S1Cache`. Also timed: `graph()` (the edge store to arrays) and the batch `add_ranges`.

`--converge-s S` (with one `--robots` size) measures instead the live view of a cold start,
on the scale formation of `bench_formations.py` (a square of side growing as sqrt(n), R at
the GGR threshold, range std 0.05 m: rigid, so its CRLB is finite; the formation above has
robots of degree 1 or 2 whose bound is unbounded): ticked at 10 Hz (20 iterations a tick in
chunks of 10, as the service does), every edge re-measured (new noise) every
`--refresh-ticks` ticks, and the aligned RMSE against the CRLB
(`bench_formations.sparse_crlb_rmse`) every `--every` ticks: the engine time (ticks / 10 Hz)
until the RMSE is within 1.5x the CRLB, or S seconds. Tick times are wall (shared machine:
see the load average) and CPU (this process).

Run: .venv/bin/python benchmarks/bench_engine_tick.py [--robots 1000 5000 10000] [--ticks 5]
     .venv/bin/python benchmarks/bench_engine_tick.py --method dcl-mds --robots 10000 --converge-s 60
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
        tick_s, cpu_s, add_s, graph_s = [], [], [], []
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
            t3, c3 = time.perf_counter(), time.process_time()
            loc.run_tick(20, t_ns, chunk=10)
            t4, c4 = time.perf_counter(), time.process_time()
            if k:  # the first tick makes the plan in both modes
                add_s.append(t1 - t0)
                graph_s.append(t2 - t1)
                tick_s.append(t4 - t3)
                cpu_s.append(c4 - c3)
        out[f"{mode}_tick_ms"] = 1e3 * float(np.median(tick_s))
        out[f"{mode}_tick_cpu_ms"] = 1e3 * float(np.median(cpu_s))
        out["add_ranges_ms"] = 1e3 * float(np.median(add_s))
        out["graph_ms"] = 1e3 * float(np.median(graph_s))
    out["rebuilt_over_kept"] = out["rebuilt_tick_ms"] / out["kept_tick_ms"]
    return out


def converge(
    n: int, seconds: float, method: str, every: int, refresh: int, crlb_m: float | None
) -> dict[str, Any]:
    """Cold start to RMSE within 1.5x the CRLB, ticked as the service ticks (see above)."""
    from bench_formations import SCALE_DENSITY, SCALE_RADIUS_FACTOR, sparse_crlb_rmse

    from dcl_gcs.engine import EngineConfig, Localizer
    from dcl_gcs.events import RangeReport
    from dcl_gcs.graph import measure
    from dcl_gcs.metrics import aligned_rmse
    from dcl_gcs.scenario import ggr_threshold, make_scenario

    side = math.sqrt(n / SCALE_DENSITY)
    radius = SCALE_RADIUS_FACTOR * ggr_threshold(n, side)
    sc = make_scenario("random", n, side, radius, 0.05, "boundary", seed=n)
    g = measure(sc, True)
    bound = crlb_m if crlb_m else sparse_crlb_rmse(sc.truth_m, g.edge_i, g.edge_j, 0.05)
    true_m = np.linalg.norm(sc.truth_m[g.edge_i] - sc.truth_m[g.edge_j], axis=1)
    rng = np.random.default_rng(0)
    ids = np.arange(n) + 1000
    loc = Localizer(EngineConfig(method=method, radius_m=radius, init_span_m=side, seed=0))
    loc.add_robot(int(ids[sc.emitter]), is_uav=True)
    out: dict[str, Any] = {"robots": n, "method": method, "crlb_m": bound, "trace": []}
    wall, cpu = [], []
    k = 0
    while k / 10.0 < seconds:
        t_ns = k * 100_000_000
        if k % refresh == 0:
            z = np.abs(true_m + rng.normal(0, 0.05, g.n_edges))
            loc.add_ranges(
                [
                    RangeReport(t_ns, a, b, r, 0.05)
                    for a, b, r in zip(
                        ids[g.edge_i].tolist(), ids[g.edge_j].tolist(), z.tolist(), strict=True
                    )
                ]
            )
        t0, c0 = time.perf_counter(), time.process_time()
        est, _ = loc.run_tick(20, t_ns, chunk=10)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        k += 1
        if k % every == 0:
            truth = sc.truth_m[[r - 1000 for r in est.robot_ids]]
            ratio = aligned_rmse(truth, est.position_m) / bound
            out["trace"].append((k / 10.0, ratio))
            print(f"  {k / 10.0:6.1f} s: RMSE {ratio:.2f}x the CRLB", flush=True)
            if ratio <= 1.5:
                break
    out["converged_s"] = k / 10.0 if out["trace"] and out["trace"][-1][1] <= 1.5 else None
    out["tick_p50_ms"] = 1e3 * float(np.median(wall))
    out["tick_p99_ms"] = 1e3 * float(np.quantile(wall, 0.99))
    out["tick_cpu_p50_ms"] = 1e3 * float(np.median(cpu))
    out["tick_cpu_p99_ms"] = 1e3 * float(np.quantile(cpu, 0.99))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, nargs="+", default=[1000, 5000, 10000])
    ap.add_argument("--ticks", type=int, default=5)
    ap.add_argument("--method", default="dcl-sparse")
    ap.add_argument("--converge-s", type=float, default=None)
    ap.add_argument("--every", type=int, default=50)
    ap.add_argument("--refresh-ticks", type=int, default=20)
    ap.add_argument("--crlb-m", type=float, default=None, help="the formation's known bound")
    args = ap.parse_args()
    res = Path(__file__).parent / "results"
    res.mkdir(exist_ok=True)
    if args.converge_s is not None:
        c = converge(
            args.robots[0],
            args.converge_s,
            args.method,
            args.every,
            args.refresh_ticks,
            args.crlb_m,
        )
        done = f"{c['converged_s']:.1f} s" if c["converged_s"] is not None else "not within"
        print(
            f"{args.method} {c['robots']:,} robots from a cold start: RMSE within 1.5x the "
            f"CRLB ({c['crlb_m']:.4f} m) after {done} at 10 Hz; tick p50 {c['tick_p50_ms']:.0f} "
            f"ms, p99 {c['tick_p99_ms']:.0f} ms wall; CPU p50 {c['tick_cpu_p50_ms']:.0f} ms, "
            f"p99 {c['tick_cpu_p99_ms']:.0f} ms"
        )
        name = f"bench_engine_converge_{args.method}.json"
        (res / name).write_text(json.dumps(c, indent=2) + "\n")
        return
    rows = []
    for n in args.robots:
        r = bench(n, args.ticks, args.method)
        rows.append(r)
        print(
            f"{args.method} {n:>6,} robots {r['edges']:>7,} edges: tick {r['kept_tick_ms']:7.1f} ms "
            f"(CPU {r['kept_tick_cpu_ms']:.1f} ms) with the S1 plan kept, "
            f"{r['rebuilt_tick_ms']:7.1f} ms rebuilt "
            f"(x{r['rebuilt_over_kept']:.2f}); add_ranges {r['add_ranges_ms']:.1f} ms, "
            f"graph() {r['graph_ms']:.1f} ms"
        )
    (res / f"bench_engine_tick_{args.method}.json").write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
