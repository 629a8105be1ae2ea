"""`dcl-gcs logs`: look into a session file (`info`) and salvage a cut one (`recover`)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

EXAMPLES = """examples:
  dcl-gcs logs info sessions/session-20250101T120000.000000Z.mcap
  dcl-gcs logs info cut.mcap --json
  dcl-gcs logs recover cut.mcap -o salvaged.mcap
"""


def add_parser(sub: Any, name: str) -> None:
    p = sub.add_parser(
        name,
        help="inspect or salvage recorded session files (MCAP)",
        description="Inspect a recorded session, or salvage every complete message of a cut one.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    verbs = p.add_subparsers(dest="logs_command", metavar="ACTION", required=True)
    info = verbs.add_parser("info", help="channels, counts, duration, robots, method")
    info.add_argument("file", metavar="FILE")
    info.add_argument("--json", action="store_true", help="print the summary as JSON")
    info.set_defaults(run=run_info)
    rec = verbs.add_parser("recover", help="salvage every complete message into a new file")
    rec.add_argument("file", metavar="IN")
    rec.add_argument("-o", "--output", required=True, metavar="OUT", help="the salvaged file")
    rec.set_defaults(run=run_recover)


def run_info(args: argparse.Namespace) -> int:
    from logs.info import format_summary, summarize

    sm = summarize(args.file)
    if args.json:
        json.dump(sm.as_dict(), sys.stdout)
        sys.stdout.write("\n")
    else:
        print(format_summary(sm))
    return 0


def run_recover(args: argparse.Namespace) -> int:
    from logs.salvage import recover

    rep = recover(args.file, args.output)
    state = f"source was cut ({rep.damage})" if rep.source_cut else "source was intact"
    print(f"recovered {rep.messages} messages into {rep.dst}; {state}")
    for topic, n in rep.channels.items():
        print(f"  {topic:<14} {n:>9}")
    return 0


def run(args: argparse.Namespace) -> int:
    return int(args.run(args))
