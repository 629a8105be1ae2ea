"""`dcl-gcs simulate`: run methods on a scenario over seeds; a table, JSON or a figure."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import numpy as np

from dcl_gcs.app.options import (
    add_method_option,
    add_scenario_options,
    add_solver_options,
    methods_from,
    parse_seeds,
    scenario_from,
    solver_from,
)
from dcl_gcs.localizability import LOCALIZED, STATUSES
from dcl_gcs.trials import TrialResult, run_batch, trial_quality

EXAMPLES = """examples:
  dcl-gcs simulate                                   # the paper's default: 25-robot lattice, R=0.4
  dcl-gcs simulate --radius 0.67 --seeds 0-19
  dcl-gcs simulate --methods baseline,dcl-sparse --noise 0.05 --plot formation.png
  dcl-gcs simulate --formation my_swarm.csv --radius 2.5 --json > runs.json
"""


def add_parser(sub: Any, name: str) -> None:
    p = sub.add_parser(
        name,
        help="run localization methods on a simulated swarm",
        description="Run each method on the scenario for every seed, from the seed's random start.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_scenario_options(p)
    add_method_option(p)
    add_solver_options(p)
    p.add_argument("--seeds", default="0-9", help="seeds: 0-9, 5, or 1,4,7 (default 0-9)")
    p.add_argument(
        "--plot", metavar="OUT.png", help="truth beside each method's aligned estimate (first seed)"
    )
    p.add_argument("--json", action="store_true", help="print every run as JSON on stdout")
    p.set_defaults(run=run)


Status = dict[tuple[str, int], tuple[str, ...]]
Std = dict[tuple[str, int], list[float | None]]


def statuses(results: list[TrialResult], scenarios: list[Any], cfg: Any) -> tuple[Status, Std]:
    """(method, seed) -> each robot's localizability status, and its position std (m,
    None where the ranges do not bound it); diverged runs left out."""
    by_seed = {s.seed: s for s in scenarios}
    status: Status = {}
    std: Std = {}
    for r in results:
        if r.diverged:
            continue
        loc, sd = trial_quality(by_seed[r.seed], r, cfg)
        status[(r.method, r.seed)] = loc.status
        std[(r.method, r.seed)] = [float(v) if np.isfinite(v) else None for v in sd]
    return status, std


def warnings(status: Status) -> list[str]:
    """One line per method whose runs have robots that are not localized."""
    lines = []
    for name in dict.fromkeys(m for m, _ in status):
        runs = {seed: st for (m, seed), st in status.items() if m == name}
        bad = {seed: st for seed, st in runs.items() if any(s != LOCALIZED for s in st)}
        if not bad:
            continue
        counts = {k: sum(st.count(k) for st in bad.values()) for k in STATUSES if k != LOCALIZED}
        what = ", ".join(f"{v} {k}" for k, v in counts.items() if v)
        first = min(bad)
        ids = [i for i, s in enumerate(bad[first]) if s != LOCALIZED][:8]
        lines.append(
            f"warning: {name}: {len(bad)} of {len(runs)} runs have robots not localized "
            f"({what}); seed {first}: robots {', '.join(map(str, ids))}"
        )
    return lines


def simulate(args: argparse.Namespace) -> tuple[dict[str, Any], list[TrialResult], list[Any]]:
    """Run every method on every seed; returns (scenario summary, results, scenarios)."""
    seeds = parse_seeds(args.seeds)
    methods = methods_from(args)
    cfg = solver_from(args)
    scenarios = [scenario_from(args, s) for s in seeds]
    results: list[TrialResult] = []
    from tqdm import tqdm

    for name in tqdm(
        methods, desc="methods", unit="method", file=sys.stderr, disable=args.json, delay=1.0
    ):
        results.extend(run_batch(scenarios, name, cfg))
    summary = {
        **scenarios[0].describe(),
        "seeds": seeds,
        "alpha": cfg.alpha,
        "beta": cfg.beta,
        "order": cfg.order,
    }
    return summary, results, scenarios


def to_json(
    summary: dict[str, Any],
    results: list[TrialResult],
    scenarios: list[Any],
    status: Status | None = None,
    std: Std | None = None,
) -> dict[str, Any]:
    truth = {s.seed: s.truth_m for s in scenarios}
    status = status or {}
    std = std or {}
    return {
        "scenario": summary,
        "runs": [
            {
                "method": r.method,
                "seed": r.seed,
                "ale": None if r.diverged else r.ale,
                "rmse_m": None if r.diverged else r.rmse_m,
                "iterations": r.iterations,
                "diverged": r.diverged,
                "truth": truth[r.seed].tolist(),
                "estimate": r.estimate_m.tolist(),
                "status": list(status.get((r.method, r.seed), ())),
                "std_m": std.get((r.method, r.seed), []),
            }
            for r in results
        ],
    }


def table(results: list[TrialResult]) -> str:
    rows = ["method        median ALE   median RMSE (m)   diverged   runs"]
    for name in dict.fromkeys(r.method for r in results):
        mine = [r for r in results if r.method == name]
        ok = [r for r in mine if not r.diverged]
        ale = np.median([r.ale for r in ok]) if ok else float("nan")
        rmse = np.median([r.rmse_m for r in ok]) if ok else float("nan")
        rows.append(
            f"{name:<12} {ale:>11.3f}   {rmse:>15.4f}   {len(mine) - len(ok):>8}   {len(mine):>4}"
        )
    return "\n".join(rows)


def _errors(summary: dict[str, Any]) -> str:
    model = summary.get("errors")
    return f"{model} range errors" if model else f"noise {summary['noise_std_m']} m"


def run(args: argparse.Namespace) -> int:
    summary, results, scenarios = simulate(args)
    status, std = statuses(results, scenarios, solver_from(args))
    for line in warnings(status):
        print(line, file=sys.stderr)
    if args.json:
        json.dump(to_json(summary, results, scenarios, status, std), sys.stdout)
        sys.stdout.write("\n")
    else:
        s = summary
        print(
            f"{s['formation']} of {s['robots']} robots, side {s['side_m']} m, R = {s['radius_m']} m "
            f"(GGR threshold {s['ggr_threshold_m']:.3f}), {_errors(s)}, UAV node {s['emitter']}, "
            f"{len(s['seeds'])} seeds"
        )
        print(table(results))
    if args.plot:
        from experiments.formation_plot import plot_formation

        first = scenarios[0]
        mine = [r for r in results if r.seed == first.seed]
        plot_formation(first, mine, args.plot)
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0
