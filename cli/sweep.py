"""`dcl-gcs sweep EXPERIMENT`: the paper's experiments over many seeds, on Dask distributed."""

from __future__ import annotations

import argparse
import logging
import shlex
import sys
from pathlib import Path
from typing import Any

from cli.options import add_method_option, methods_from

EXPERIMENT_HELP = """experiments (one per figure of the paper):
  beta           ALE against the S1 gain beta, 25 and 49 robots, Theorem 1's bounds drawn
  uav-placement  ALE against the UAV's distance from the centre, 25 and 36 robots, R = GGR
  formation      truth and each method's final aligned estimate at R = 0.4
  sparsity       ALE against iteration for R = 0.4, 0.67 and 1.5
  configuration  ALE against R for the square and the random formation
  noise          ALE against range noise std 0 to 0.3 m at R = 0.4
  robots         ALE against robot count, 9 to 64 (--max-robots for more)
  all            every one of them

examples:
  dcl-gcs sweep noise --quick                       # smoke run, under a minute
  dcl-gcs sweep all                                 # default size: 20 seeds per point
  dcl-gcs sweep robots --max-robots 144 --seeds 40
  dcl-gcs sweep all --scheduler tcp://10.0.0.5:8786 # a running Dask cluster
  dcl-gcs sweep all --publish docs/sweep            # also copy REPORT.md and figures there
"""


def add_parser(sub: Any, name: str) -> None:
    p = sub.add_parser(
        name,
        help="reproduce the paper's experiments over many seeds on Dask",
        description=(
            "Run one experiment per figure of the paper (or all) as batches of vectorised "
            "trials on Dask, then write results.csv, one PNG per figure and REPORT.md."
        ),
        epilog=EXPERIMENT_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("experiment", help="an experiment name, a comma list, or all")
    add_method_option(p)
    p.add_argument(
        "--seeds", type=int, default=None, metavar="N", help="seeds per point (default 20; quick 3)"
    )
    p.add_argument(
        "--first-seed", type=int, default=0, metavar="S", help="seeds are S..S+N-1 (default 0)"
    )
    p.add_argument(
        "--iterations",
        type=int,
        default=None,
        help="iterations per trial (default 2000; quick 300)",
    )
    p.add_argument("--alpha", type=float, default=0.5, help="direct-edge gain (default 0.5)")
    p.add_argument(
        "--quick", action="store_true", help="a smoke run: 3 seeds, 300 iterations, fewer points"
    )
    p.add_argument(
        "--max-robots",
        type=int,
        default=64,
        metavar="N",
        help="robots experiment goes up to N (default 64)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("sweep-out"),
        metavar="DIR",
        help="output directory (default sweep-out/)",
    )
    p.add_argument(
        "--publish",
        type=Path,
        default=None,
        metavar="DIR",
        help="also copy REPORT.md and the figures to DIR",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:PORT",
        help="a running Dask scheduler (default: a LocalCluster)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="LocalCluster worker processes (default one per core)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from dcl_gcs.solver import SolverConfig
    from experiments.pipeline import run_sweep
    from experiments.plan import make_plan
    from experiments.runner import check_address

    SolverConfig(alpha=args.alpha)  # validates the gain before any cluster starts
    plan = make_plan(
        args.experiment,
        methods_from(args),
        n_seeds=args.seeds,
        first_seed=args.first_seed,
        quick=args.quick,
        iterations=args.iterations,
        max_robots=args.max_robots,
        alpha=args.alpha,
    )
    if args.scheduler is not None:
        check_address(args.scheduler)
        if args.workers is not None:
            logging.getLogger(__name__).warning("--workers is ignored with --scheduler")
    argv = sys.argv[1:] if sys.argv and sys.argv[0].endswith("dcl-gcs") else []
    res = run_sweep(
        plan,
        args.out,
        scheduler=args.scheduler,
        workers=args.workers,
        progress=not args.no_progress,
        publish=args.publish,
        command=shlex.join(["dcl-gcs", *argv]) if argv else "",
    )
    print(
        f"{res.n_tasks} tasks, {plan.n_trials} trials in {res.compute_s:.1f} s "
        f"(wall {res.wall_s:.1f} s); wrote {res.results_csv} ({res.n_rows} rows), "
        f"{len(res.figures)} figures, {res.report}"
    )
    for c in res.claims:
        print(f"  {c.verdict:>16}: {c.title}")
    return 0
