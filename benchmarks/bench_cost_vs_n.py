"""Cost of an engine tick against the number of robots, for every method (issue 14).

Each size is a random formation at one robot per m^2 with R = 1.5 m (mean degree about 7)
and the UAV at the boundary node. A `Localizer` with the service's defaults gets every edge
once per tick with fresh noise (a steady swarm: same topology), through `add_range_columns`
as gateway datagrams arrive, and runs `run_tick(20, chunk=10)`, what a 10 Hz service tick
runs. Reported per method and size: the cold tick (the first: start, S1 plan, structures)
and the median of the warm ticks after it (wall and process CPU, each with its p90), with
`add_range_columns`' share.

A method whose warm tick passes `--budget-s` is not run at larger sizes (the plot shows
where it stopped). Writes benchmarks/results/bench_cost_vs_n.json and, with matplotlib,
docs/cost_vs_n.png (log-log, the 100 ms tick budget of a 10 Hz service drawn).

Run: .venv/bin/python benchmarks/bench_cost_vs_n.py [--robots 25 100 ... 20000] [--ticks 4]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

HERE = Path(__file__).resolve().parent
SIZES = (25, 100, 500, 1000, 2000, 5000, 10000, 20000)
TICK_BUDGET_MS = 100.0  # a 10 Hz service


def tick_costs(method: str, n: int, ticks: int) -> dict[str, Any]:
    """Cold and warm tick times (ms) of `method` on an n-robot formation."""
    from dcl_gcs.engine import EngineConfig, Localizer
    from dcl_gcs.events import RangeColumns
    from dcl_gcs.graph import measure
    from dcl_gcs.scenario import make_scenario

    side_m = math.sqrt(n)
    sc = make_scenario("random", n, side_m=side_m, radius_m=1.5, noise_std_m=0.01, seed=1)
    g = measure(sc, True)
    rng = np.random.default_rng(0)
    ids = np.arange(n, dtype=np.int64) + 1000
    src, dst = ids[g.edge_i], ids[g.edge_j]
    std = np.full(g.n_edges, 0.01)
    loc = Localizer(EngineConfig(method=method, radius_m=1.5, init_span_m=side_m, seed=0))
    loc.add_robot(int(ids[sc.emitter]), is_uav=True)
    add_ms, tick_ms, cpu_ms = [], [], []
    for k in range(ticks + 1):
        t_ns = k * 100_000_000
        cols = RangeColumns(
            np.full(g.n_edges, t_ns, dtype=np.int64),
            src,
            dst,
            np.abs(g.range_m + rng.normal(0, 0.01, g.n_edges)),
            std,
        )
        t0 = time.perf_counter()
        loc.add_range_columns(cols)
        t1, c1 = time.perf_counter(), time.process_time()
        loc.run_tick(20, t_ns, chunk=10)
        t2, c2 = time.perf_counter(), time.process_time()
        add_ms.append(1e3 * (t1 - t0))
        tick_ms.append(1e3 * (t2 - t1))
        cpu_ms.append(1e3 * (c2 - c1))
    return {
        "method": method,
        "robots": n,
        "edges": int(g.n_edges),
        "cold_tick_ms": tick_ms[0],
        "warm_tick_ms": float(np.median(tick_ms[1:])),
        "warm_tick_p90_ms": float(np.percentile(tick_ms[1:], 90)),
        "warm_cpu_ms": float(np.median(cpu_ms[1:])),
        "warm_cpu_p90_ms": float(np.percentile(cpu_ms[1:], 90)),
        "add_ranges_ms": float(np.median(add_ms[1:])),
    }


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    for method in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == method]
        n = [r["robots"] for r in mine]
        (line,) = ax.loglog(n, [r["warm_tick_ms"] for r in mine], "o-", label=method)
        ax.loglog(n, [r["cold_tick_ms"] for r in mine], ":", color=line.get_color(), lw=1)
    ax.axhline(TICK_BUDGET_MS, color="0.3", ls="--", lw=1)
    ax.text(30, TICK_BUDGET_MS * 1.1, "10 Hz tick budget", color="0.3", fontsize=8)
    sizes = sorted({r["robots"] for r in rows})
    ax.set_xticks(sizes, [f"{n:,}" for n in sizes], fontsize=8)
    ax.minorticks_off()
    ax.set_xlabel("robots")
    ax.set_ylabel("engine tick (ms): warm, solid; cold start, dotted")
    ax.set_title("Engine tick vs swarm size (20 iterations, R = 1.5 m, 1 robot/m²)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    from dcl_gcs.methods import METHODS

    ap = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog="Figures land in docs/BENCHMARKS.md by hand, with the load average of the run.",
    )
    ap.add_argument("--robots", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("--methods", default=",".join(METHODS), help="comma list (default: all)")
    ap.add_argument("--ticks", type=int, default=4, help="warm ticks per point (default 4)")
    ap.add_argument(
        "--budget-s",
        type=float,
        default=20.0,
        help="a method whose warm tick passes this is not run at larger sizes (default 20)",
    )
    ap.add_argument("--plot", type=Path, default=HERE.parent / "docs" / "cost_vs_n.png")
    args = ap.parse_args()
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = sorted(set(methods) - set(METHODS))
    if unknown:
        ap.error(f"unknown method(s) {', '.join(unknown)}; have {', '.join(METHODS)}")
    rows: list[dict[str, Any]] = []
    stopped: dict[str, int] = {}
    points = [(m, n) for m in methods for n in sorted(args.robots)]
    for method, n in tqdm(points, desc="ticks", unit="point"):
        if method in stopped:
            continue
        r = tick_costs(method, n, args.ticks)
        rows.append(r)
        tqdm.write(
            f"{method:>10} {n:>6,} robots {r['edges']:>7,} edges: warm tick "
            f"{r['warm_tick_ms']:9.1f} ms (p90 {r['warm_tick_p90_ms']:.1f}; CPU "
            f"{r['warm_cpu_ms']:.1f}, p90 {r['warm_cpu_p90_ms']:.1f}), cold {r['cold_tick_ms']:9.1f} ms, "
            f"add_range_columns {r['add_ranges_ms']:6.1f} ms"
        )
        if r["warm_tick_ms"] > 1e3 * args.budget_s:
            stopped[method] = n
    for method, n in stopped.items():
        print(f"{method}: over the {args.budget_s:g} s budget at {n:,} robots; larger not run")
    out = HERE / "results"
    out.mkdir(exist_ok=True)
    (out / "bench_cost_vs_n.json").write_text(json.dumps(rows, indent=2) + "\n")
    plot(rows, args.plot)
    print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()
