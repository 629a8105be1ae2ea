"""What `python -m campaign` and `dcl-gcs campaign` run: the cases, then their table.

The options are defined once, by the command (`cli/campaign.py`), so that
`dcl-gcs campaign --help` answers in a runtime install too.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import time
from pathlib import Path

from campaign import run_campaign
from campaign.report import Row, render_report
from campaign.sizes import CI, LONG
from cli.campaign import NOT_HERE, DevToolingMissing

DEV_EXTRAS = ("hypothesis", "schemathesis", "httpx")

INTRO = """# Reliability

One row per case: what was done, how much, what was lost, and the command that reproduces it.
`python -m campaign` runs the CI sizes (a slow test runs every case at tiny sizes in CI too);
`python -m campaign --long` runs the full sizes (10-minute soak, 120,000 fuzzed datagrams).
`python -m campaign --out docs/RELIABILITY.md` rewrites this page.

The `attacks` group holds one case per defect of issue 11 (a hostile or broken peer on
127.0.0.1, a misconfiguring user). Each row's "what was done" quotes the issue's figure for the
old code ("Before", measured by the issue on the code before the fix; that code is gone, so the
campaign does not re-run it) and the row gives the figure now held. The service runs as a user
runs it: `dcl-gcs serve` as a subprocess, or `live_service(...)` in-process with real sockets;
the attackers and the emulated vehicles run in their own processes."""


def check_dev_extras() -> None:
    """DevToolingMissing naming the dev extras the cases need that are not installed."""
    missing = [name for name in DEV_EXTRAS if importlib.util.find_spec(name) is None]
    if missing:
        raise DevToolingMissing(f"{NOT_HERE} (missing: {', '.join(missing)})")


def run(args: argparse.Namespace) -> int:
    """Run the cases `args` selects, print or write the table; 0 when every case held."""
    check_dev_extras()

    def progress(r: Row) -> None:
        print(f"{r.case:<14} {'pass' if r.ok else 'FAIL'} ({r.wall_s:.0f} s) {r.lost}", flush=True)

    only = [c.strip() for c in args.only.split(",") if c.strip()] if args.only else None
    t0 = time.perf_counter()
    rows = run_campaign(LONG if args.long else CI, only, progress)
    text = render_report(rows, args.long, time.perf_counter() - t0, INTRO)
    if args.out:
        Path(args.out).write_text(text)
    else:
        print(text)
    if args.json:
        Path(args.json).write_text(json.dumps([dataclasses.asdict(r) for r in rows], indent=1))
    return 0 if all(r.ok for r in rows) else 1
