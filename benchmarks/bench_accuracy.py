"""Accuracy of `dcl-mds` and `central` against the issue's targets (issue 7), measured here.

Every figure is a median over the seeds (default 20), all methods on the same scenarios
(same formation, noise and random start per seed), 2,000 iterations for the iterative ones.

Targets (dcl-mds; `central` is listed beside it):
  T1 25-robot lattice, R = 0.4, noise 0:     median ALE <= 5% of baseline's
  T2 same, noise std 0.05:                   median ALE <= 1.25 x central's
  T3 lattice, R = 1.5, noise std 0.05:       median aligned RMSE <= 1.2 x median CRLB
  T4 random 25 / 49 robots, R in {0.4, 0.67}: noise 0 -> ALE <= 5% of baseline's,
     noise 0.05 -> ALE <= 1.25 x central's; and always ALE <= dcl-sparse's.

    .venv/bin/python benchmarks/bench_accuracy.py [--seeds 20] [--iterations 2000] [--out DIR]
        [--tick-robots 200]   # also: one service tick (Localizer.step(20, now)) per method

Exit status 0 when every target passes, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dcl_gcs.metrics import crlb_rmse
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import SolverConfig
from dcl_gcs.trials import measured_graph, run_batch

METHODS = ("baseline", "dcl-sparse", "central", "dcl-mds")
NEW = "dcl-mds"
ABS_TOL = 1e-6


@dataclass(frozen=True)
class Cell:
    formation: str
    robots: int
    radius_m: float
    noise_m: float

    @property
    def label(self) -> str:
        return f"{self.formation} n={self.robots} R={self.radius_m} noise={self.noise_m}"


def run_cell(cell: Cell, seeds: int, cfg: SolverConfig) -> dict[str, dict[str, float]]:
    """Median ALE / RMSE / diverged count per method, and the median CRLB."""
    scenarios = [
        make_scenario(cell.formation, cell.robots, 1.0, cell.radius_m, cell.noise_m, seed=s)
        for s in range(seeds)
    ]
    out: dict[str, dict[str, float]] = {}
    for name in METHODS:
        t0 = time.perf_counter()
        res = run_batch(scenarios, name, cfg)
        ok = [r for r in res if not r.diverged]
        out[name] = {
            "ale": float(np.median([r.ale for r in ok])) if ok else float("nan"),
            "rmse_m": float(np.median([r.rmse_m for r in ok])) if ok else float("nan"),
            "diverged": float(len(res) - len(ok)),
            "seconds": time.perf_counter() - t0,
        }
    crlb = [crlb_rmse(s.truth_m, measured_graph(s), cell.noise_m) for s in scenarios]
    out["crlb"] = {"rmse_m": float(np.median(crlb))}
    return out


def check(
    name: str, measured: float, reference: float, factor: float, what: str
) -> tuple[str, bool]:
    """One target line: measured <= factor * reference. Values below ABS_TOL count as 0
    (noise-free runs that both converge leave only rounding, where a ratio means nothing)."""
    m, ref = (v if v > ABS_TOL else 0.0 for v in (measured, reference))
    ok = m <= factor * ref
    ratio = f"{m / ref:8.3f}" if ref > 0 else ("    both 0" if m == 0 else "     inf")
    text = f"{'PASS' if ok else 'FAIL'}  {name:<36} {what:<26} {measured:9.3g} vs {reference:9.3g}"
    return f"{text}  ratio {ratio} (limit {factor:g})", ok


def tick_cost_ms(method: str, robots: int, ticks: int = 40) -> tuple[float, float]:
    """(median ms of the last half of the ticks, ALE per ordered pair at the end) of the
    engine fed like the service: both ends report every edge each tick, 20 iterations."""
    from dcl_gcs.engine import EngineConfig, Localizer
    from dcl_gcs.events import RangeReport
    from dcl_gcs.metrics import ale

    side = float(np.sqrt(robots / 25.0))  # the paper's density: 25 robots per unit square
    sc = make_scenario("random", robots, side, 0.4, 0.01, seed=1)
    g = measured_graph(sc)
    eng = Localizer(EngineConfig(method=method, radius_m=0.4, init_span_m=side))
    if sc.emitter is not None:
        eng.add_robot(sc.emitter + 1, is_uav=True)
    times = []
    est = eng.estimate(0)
    for t in range(ticks):
        now = t * 100_000_000
        for i, j, z in zip(g.edge_i, g.edge_j, g.range_m, strict=True):
            eng.add_range(RangeReport(now, int(i) + 1, int(j) + 1, float(z), 0.01))
            eng.add_range(RangeReport(now, int(j) + 1, int(i) + 1, float(z), 0.01))
        t0 = time.perf_counter()
        est = eng.step(20, now)
        times.append(time.perf_counter() - t0)
    truth = sc.truth_m[[r - 1 for r in est.robot_ids]]
    return 1e3 * float(np.median(times[ticks // 2 :])), ale(truth, est.position_m) / (
        robots * (robots - 1)
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--iterations", type=int, default=2000)
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    ap.add_argument("--tick-robots", type=int, default=0, help="also time a service tick")
    args = ap.parse_args(argv)
    if args.tick_robots:
        ref_ms, _ = tick_cost_ms("dcl-sparse", args.tick_robots)
        print(f"service tick, {args.tick_robots} robots, Localizer.step(20, now):")
        for name in ("dcl-sparse", "central", "dcl-mds"):
            ms, per_pair = tick_cost_ms(name, args.tick_robots)
            print(
                f"  {name:<11} {ms:6.2f} ms ({ms / ref_ms:4.2f} x dcl-sparse)  ALE/pair {per_pair:.4f}"
            )
    cfg = SolverConfig(iterations=args.iterations)
    cells = [
        Cell("lattice", 25, 0.4, 0.0),
        Cell("lattice", 25, 0.4, 0.05),
        Cell("lattice", 25, 1.5, 0.05),
    ] + [Cell("random", n, r, s) for n in (25, 49) for r in (0.4, 0.67) for s in (0.0, 0.05)]
    results: dict[str, dict[str, dict[str, float]]] = {}
    print(f"median over {args.seeds} seeds, {args.iterations} iterations")
    head = f"{'scenario':<36}" + "".join(f"{m:>13}" for m in METHODS) + f"{'CRLB':>9}"
    print("ALE (RMSE m)\n" + head)
    for cell in cells:
        res = run_cell(cell, args.seeds, cfg)
        results[cell.label] = res
        row = f"{cell.label:<36}" + "".join(
            f"{res[m]['ale']:>7.2f}({res[m]['rmse_m']:.3f})" for m in METHODS
        )
        print(row + f"{res['crlb']['rmse_m']:>9.4f}", flush=True)
    lines: list[tuple[str, bool]] = []
    for cell in cells:
        r = results[cell.label]
        new = r[NEW]
        if cell.radius_m == 1.5:
            lines.append(check(cell.label, new["rmse_m"], r["crlb"]["rmse_m"], 1.2, "RMSE vs CRLB"))
            continue
        if cell.noise_m == 0.0:
            lines.append(
                check(cell.label, new["ale"], r["baseline"]["ale"], 0.05, "ALE vs baseline")
            )
        else:
            lines.append(check(cell.label, new["ale"], r["central"]["ale"], 1.25, "ALE vs central"))
        if cell.formation == "random":
            lines.append(
                check(cell.label, new["ale"], r["dcl-sparse"]["ale"], 1.0, "ALE vs dcl-sparse")
            )
        if new["diverged"]:
            lines.append((f"FAIL  {cell.label:<36} {int(new['diverged'])} runs diverged", False))
    print(f"\ntargets for {NEW}")
    for text, _ in lines:
        print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "bench_accuracy.json"
    path.write_text(json.dumps({"seeds": args.seeds, "cells": results}, indent=1))
    print(f"wrote {path}", file=sys.stderr)
    return 0 if all(ok for _, ok in lines) else 1


if __name__ == "__main__":
    sys.exit(main())
