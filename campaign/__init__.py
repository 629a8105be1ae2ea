"""The reliability campaign (issues 8 and 11): load, faults, bad input and attacks, one Row
per case.

Dev tooling, not part of a runtime install: it drives the real service, the CLI and
third-party testers (hypothesis, schemathesis, httpx: the dev extras), so it runs from a
source checkout after `make setup`:

    .venv/bin/python -m campaign [--long] [--only CASES] [--out FILE.md] [--json FILE]

(`dcl-gcs campaign` runs the same from a source checkout.) run_campaign(sizes, only) runs
the cases in order; a case that cannot measure what it checks raises CampaignFailure, and
its row fails with the reason.

registry   `@case(group)` marks a case; `cases()` finds them all, in run order
report     Row (one per case), `row(...)` to build one, the Markdown table
sizes      how big each case runs: CI (default), LONG (`--long`), TINY (the test)
harness    what the cases share: the synthetic clock, link and swarm, a session, the feed
           loop, the CLI as a subprocess, free ports
errors     CampaignFailure, and `need(value, missing)` for values a case cannot go without
load, faults, bad_input   the cases
attacks, attacks_edge     the attack cases (issue 11); their attackers and honest peers run
           in their own processes (attack_peers); mcap_bombs builds the bomb files
cli        what `python -m campaign` and `dcl-gcs campaign` run

Adding a case is a one-file change: in the module of its group (or a new module here),
write a function `NAME(sizes: Sizes) -> Row` marked `@case("GROUP")` (GROUP: load, faults,
bad_input or attacks), returning `row("NAME", "GROUP", what was done, how much, what was lost,
failed checks, figures, sizes.long)`; give it a size in `Sizes` if it needs one. It then
runs in the campaign, in `--only NAME`, in the table and in the test that runs every case
at TINY sizes (tests/campaign).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence

from campaign.errors import CampaignFailure
from campaign.registry import cases
from campaign.report import Row
from campaign.sizes import Sizes
from dcl_gcs.errors import ConfigError

__all__ = ["CampaignFailure", "Row", "Sizes", "cases", "run_campaign"]

log = logging.getLogger(__name__)


def run_campaign(
    sizes: Sizes, only: Sequence[str] | None = None, progress: Callable[[Row], None] | None = None
) -> list[Row]:
    """Run every case (or those in `only`); a case that fails or crashes becomes a failed row."""
    from dataclasses import replace

    from campaign.report import row

    table = cases()
    names = list(only) if only else list(table)
    unknown = [n for n in names if n not in table]
    if unknown:
        raise ConfigError(f"unknown case(s) {', '.join(unknown)}; cases: {', '.join(table)}")
    rows = []
    for name in names:
        c = table[name]
        t0 = time.perf_counter()
        try:
            r = c(sizes)
        except CampaignFailure as exc:  # the case could not measure: its row says why
            log.warning("case %s could not run: %s", name, exc)
            r = row(name, c.group, "could not run", "-", "-", [str(exc)], {}, sizes.long)
        except Exception as exc:  # a crash is a finding, not the end of the campaign
            log.exception("case %s crashed", name)
            r = row(
                name, c.group, "crashed", "-", "-", [f"{type(exc).__name__}: {exc}"], {}, sizes.long
            )
        r = replace(r, wall_s=round(time.perf_counter() - t0, 1))
        rows.append(r)
        if progress is not None:
            progress(r)
    return rows
