"""`dcl-gcs campaign`: the reliability campaign (load, faults, bad input) and its table.

The campaign is dev tooling (top-level `campaign/`, not installed by a runtime install):
this command runs it when it can be imported, from an editable install's source checkout
too, and otherwise says so in one line.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import dcl_gcs
from dcl_gcs.errors import DclError

NOT_HERE = "campaign is dev tooling: run it from a source checkout with the dev extras: make setup"

EXAMPLES = """examples (from a source checkout; `python -m campaign` takes the same options):
  dcl-gcs campaign                          # CI sizes (about 3-4 min), table on stdout
  dcl-gcs campaign --out docs/RELIABILITY.md
  dcl-gcs campaign --long --out docs/RELIABILITY.md   # 10-min soak, >= 100,000 fuzzed datagrams
  dcl-gcs campaign --only soak,fuzz --json figures.json
"""


class DevToolingMissing(DclError):
    """The campaign (dev tooling) is not importable here."""


def add_parser(sub: Any, name: str) -> None:
    p = sub.add_parser(
        name,
        help="run the reliability campaign (load, faults, bad input) and write its table",
        description="Run every reliability case and write one table row per case. Dev "
        "tooling: it runs from a source checkout with the dev extras (make setup).",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--long", action="store_true", help="the issue's full sizes (about 15 min)")
    p.add_argument("--only", metavar="CASES", help="comma-separated case names")
    p.add_argument("--out", metavar="FILE.md", help="write the Markdown report here")
    p.add_argument("--json", metavar="FILE", help="write every row's figures as JSON")
    p.set_defaults(run=run)


def source_checkout() -> Path | None:
    """The source checkout dcl_gcs is imported from, if it holds the campaign."""
    root = Path(dcl_gcs.__file__).resolve().parents[1]
    return root if (root / "campaign" / "__init__.py").is_file() else None


def _import_cli() -> ModuleType | None:
    """`campaign.cli`, or None when there is no campaign; DevToolingMissing when the
    campaign is there but something it imports is not."""
    try:
        return importlib.import_module("campaign.cli")
    except ModuleNotFoundError as exc:
        if exc.name in ("campaign", "campaign.cli"):
            return None
        raise DevToolingMissing(f"{NOT_HERE} (missing: {exc.name})") from None


def campaign_cli() -> ModuleType:
    """`campaign.cli`, importable or from the source checkout; else DevToolingMissing."""
    cli = _import_cli()
    if cli is None and (root := source_checkout()) is not None:
        sys.path.append(str(root))
        cli = _import_cli()
    if cli is None:
        raise DevToolingMissing(NOT_HERE)
    return cli


def run(args: argparse.Namespace) -> int:
    return int(campaign_cli().run(args))
