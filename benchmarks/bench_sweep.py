"""Speed of `dcl-gcs sweep` on Dask, measured in the same run.

1. Speed-up of 2 LocalCluster workers over 1 on the same tasks (the `configuration`
   experiment at default size, every registered method). Target >= 1.7x on 2 cores.
   Times are the task phase only (cluster start-up is printed beside it).
2. `sweep all` at its default size (20 seeds per point, 2000 iterations) with one worker per
   core, start-up, figures and report included. Target <= 15 min.

    .venv/bin/python benchmarks/bench_sweep.py [--skip-full] [--out DIR]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from dcl_gcs.methods import METHODS
from experiments.pipeline import compute, run_sweep
from experiments.plan import make_plan
from experiments.runner import default_workers


def bench_speedup(experiment: str) -> None:
    plan = make_plan(experiment, list(METHODS))
    times = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        rows, _, compute_s = compute(plan, None, workers, progress=False)
        times[workers] = compute_s
        print(
            f"[1] {experiment}: {len(plan.tasks())} tasks, {plan.n_trials} trials on {workers} worker(s): "
            f"tasks {compute_s:.1f} s (with cluster start/stop {time.perf_counter() - t0:.1f} s), {len(rows)} rows"
        )
    ratio = times[1] / times[2]
    print(
        f"    speed-up of 2 workers over 1: {ratio:.2f}x  [{'PASS' if ratio >= 1.7 else 'FAIL'} >= 1.7x]"
    )


def bench_full(out: Path) -> None:
    plan = make_plan("all", list(METHODS))
    workers = default_workers()
    t0 = time.perf_counter()
    res = run_sweep(plan, out, workers=workers, progress=False, command="dcl-gcs sweep all")
    wall = time.perf_counter() - t0
    print(
        f"[2] sweep all, default size: {res.n_tasks} tasks, {plan.n_trials} trials, {len(plan.methods)} methods, "
        f"{workers} workers: tasks {res.compute_s:.1f} s, wall {wall:.1f} s ({wall / 60:.1f} min)  "
        f"[{'PASS' if wall <= 900 else 'FAIL'} <= 15 min]; wrote {res.report}"
    )
    for c in res.claims:
        print(f"    {c.verdict:>16}: {c.title}: {c.summary}")


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--experiment",
        default="configuration",
        help="the work for the speed-up (default configuration)",
    )
    ap.add_argument("--skip-full", action="store_true", help="only the speed-up")
    ap.add_argument(
        "--out", type=Path, default=None, help="where `sweep all` writes (default a temp dir)"
    )
    args = ap.parse_args()
    bench_speedup(args.experiment)
    if not args.skip_full:
        if args.out is not None:
            bench_full(args.out)
        else:
            with tempfile.TemporaryDirectory() as tmp:
                bench_full(Path(tmp))


if __name__ == "__main__":
    main()
