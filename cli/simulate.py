"""`dcl-gcs simulate`: run methods on a scenario over seeds; a table, JSON or a figure."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from cli.options import (
    add_method_option,
    add_scenario_options,
    add_solver_options,
    methods_from,
    parse_seeds,
    scenario_from,
    solver_from,
)
from dcl_gcs.trials import TrialResult, run_batch
from experiments.simulate import describe, statuses, table, to_json, warnings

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


def run(args: argparse.Namespace) -> int:
    summary, results, scenarios = simulate(args)
    status, std = statuses(results, scenarios, solver_from(args))
    for line in warnings(status):
        print(line, file=sys.stderr)
    if args.json:
        json.dump(to_json(summary, results, scenarios, status, std), sys.stdout)
        sys.stdout.write("\n")
    else:
        print(describe(summary))
        print(table(results))
    if args.plot:
        from experiments.formation_plot import plot_formation

        first = scenarios[0]
        mine = [r for r in results if r.seed == first.seed]
        plot_formation(first, mine, args.plot)
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0
