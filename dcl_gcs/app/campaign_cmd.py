"""`dcl-gcs campaign`: the reliability campaign (load, faults, bad input) and its table."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

EXAMPLES = """examples:
  dcl-gcs campaign                          # CI sizes (about 3-4 min), table on stdout
  dcl-gcs campaign --out docs/RELIABILITY.md
  dcl-gcs campaign --long --out docs/RELIABILITY.md   # 10-min soak, >= 100,000 fuzzed datagrams
  dcl-gcs campaign --only soak,fuzz --json figures.json
"""


def add_parser(sub: Any, name: str) -> None:
    p = sub.add_parser(
        name,
        help="run the reliability campaign (load, faults, bad input) and write its table",
        description="Run every reliability case and write one table row per case.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--long", action="store_true", help="the issue's full sizes (about 15 min)")
    p.add_argument("--only", metavar="CASES", help="comma-separated case names")
    p.add_argument("--out", metavar="FILE.md", help="write the Markdown report here")
    p.add_argument("--json", metavar="FILE", help="write every row's figures as JSON")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import dataclasses
    import time

    from campaign import run_campaign
    from campaign.report import Row, render_report
    from campaign.sizes import CI, LONG

    def progress(r: Row) -> None:
        print(f"{r.case:<14} {'pass' if r.ok else 'FAIL'} ({r.wall_s:.0f} s) {r.lost}", flush=True)

    only = [c.strip() for c in args.only.split(",") if c.strip()] if args.only else None
    t0 = time.perf_counter()
    rows = run_campaign(LONG if args.long else CI, only, progress)
    text = render_report(rows, args.long, time.perf_counter() - t0)
    if args.out:
        Path(args.out).write_text(text)
    else:
        print(text)
    if args.json:
        Path(args.json).write_text(json.dumps([dataclasses.asdict(r) for r in rows], indent=1))
    return 0 if all(r.ok for r in rows) else 1
