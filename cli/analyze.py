"""`dcl-gcs analyze`: accuracy over time of recorded sessions with truth; PNGs and a report."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

EXAMPLES = """examples:
  dcl-gcs analyze sessions/session-20250101T120000.000000Z.mcap
  dcl-gcs analyze live.mcap replay-baseline.mcap -o report/     # side by side
  dcl-gcs analyze run.mcap --converge 0.01 --flip 0.2
  dcl-gcs analyze sessions/*.mcap --workers 2 -o fleet/       # a fleet on a local Dask cluster
  dcl-gcs analyze sessions/*.mcap --scheduler tcp://10.0.0.5:8786   # or a running one
"""


def add_parser(sub: Any, name: str) -> None:
    p = sub.add_parser(
        name,
        help="ALE, aligned RMSE, CRLB, convergence and flips of recorded sessions",
        description=(
            "Score every recorded estimate against the recorded ground truth: ALE and aligned "
            "RMSE over time, per-robot error, the CRLB, time to converge, flipped robots, link "
            "statistics. Writes report.md, figures.json and PNG plots."
        ),
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("files", nargs="+", metavar="FILE", help="session files (MCAP)")
    p.add_argument(
        "-o",
        "--output",
        default="analysis",
        metavar="DIR",
        help="output folder (default analysis/)",
    )
    p.add_argument(
        "--converge",
        type=float,
        default=0.02,
        metavar="M",
        help="converged once ALE/(n(n-1)) stays below this, m (default 0.02)",
    )
    p.add_argument(
        "--flip",
        type=float,
        default=0.1,
        metavar="M",
        help="flipped: final aligned error above this, m (default 0.1)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="analyse the files on a Dask LocalCluster of N worker processes (default: "
        "one file after another here)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:PORT",
        help="analyse the files on a running Dask scheduler (its workers read the paths)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


FLEET_PRELOAD = ("logs.analysis",)  # what a worker's first task would import


def analyze_fleet(
    paths: list[str], opts: Any, scheduler: str | None, workers: int | None
) -> list[Any]:
    """`logs.analysis.analyze_file` of every path on Dask (a LocalCluster of `workers`, or
    `scheduler`), results in the order of `paths`; a failing file raises its own error."""
    from experiments.runner import dask_client

    with dask_client(scheduler, workers, preload=FLEET_PRELOAD) as client:
        return analyze_on(client, paths, opts)


def analyze_on(client: Any, paths: list[str], opts: Any) -> list[Any]:
    """`analyze_file` of every path on a connected distributed.Client, in path order."""
    from dataclasses import replace

    from distributed import as_completed
    from tqdm import tqdm

    from logs.analysis import analyze_file

    quiet = replace(opts, progress=False)
    futures = [client.submit(analyze_file, path, quiet, pure=False) for path in paths]
    index = {f.key: k for k, f in enumerate(futures)}
    out: list[Any] = [None] * len(paths)
    with tqdm(
        total=len(paths), desc="files", unit="file", file=sys.stderr, disable=not opts.progress
    ) as bar:
        for fut in as_completed(futures, loop=client.loop):
            out[index[fut.key]] = fut.result()
            bar.update(1)
    return out


def run(args: argparse.Namespace) -> int:
    from logs.analysis import AnalysisOptions, analyze
    from logs.report import write_report

    opts = AnalysisOptions(
        converge_pair_error_m=args.converge, flip_error_m=args.flip, progress=not args.no_progress
    )
    if args.scheduler is not None or args.workers is not None:
        from experiments.runner import check_address
        from logs.errors import LogError

        if args.scheduler is not None:
            check_address(args.scheduler)
        missing = [f for f in args.files if not Path(f).is_file()]
        if missing:  # before any cluster starts
            raise LogError(f"no such session file: {missing[0]}")
        files = analyze_fleet(list(args.files), opts, args.scheduler, args.workers)
    else:
        files = analyze(args.files, opts)
    written = write_report(files, opts, Path(args.output))
    for f in files:
        for note in f.notes:
            print(f"{f.path.name}: {note}", file=sys.stderr)
        for r in f.runs:
            conv = "never" if r.converge_s is None else f"{r.converge_s:.2f} s"
            crlb = "-" if r.crlb_rmse_m is None else f"{r.crlb_rmse_m:.4g} m"
            print(
                f"{f.path.name} [{r.method}]: final ALE {r.final_ale:.4g}, RMSE {r.final_rmse_m:.4g} m, "
                f"CRLB {crlb}, converged {conv}, flipped {len(r.flipped)}"
            )
    print(f"wrote {', '.join(str(p) for p in written)}", file=sys.stderr)
    return 0
