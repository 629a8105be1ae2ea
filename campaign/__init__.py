"""The reliability campaign (issue 8): load, faults and bad input, one Row per case.

run_campaign(sizes, only) runs the cases in order; `dcl-gcs campaign` writes the table.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence

from campaign.report import Row
from campaign.sizes import Sizes
from dcl_gcs.errors import ConfigError

log = logging.getLogger(__name__)


def cases() -> dict[str, Callable[[Sizes], Row]]:
    """Case name -> function, in the order the campaign runs them."""
    from campaign import bad_input, faults, load

    return {
        "soak": load.soak,
        "ws_churn": load.ws_churn,
        "sigkill": faults.sigkill,
        "disk_full": faults.disk_full,
        "silence": faults.silence,
        "reboot": faults.reboot,
        "link_loss": faults.link_loss,
        **bad_input.CASES,
    }


def run_campaign(
    sizes: Sizes, only: Sequence[str] | None = None, progress: Callable[[Row], None] | None = None
) -> list[Row]:
    """Run every case (or those in `only`); an exception in a case becomes a failed row."""
    from dataclasses import replace

    from campaign.report import row

    table = cases()
    names = list(only) if only else list(table)
    unknown = [n for n in names if n not in table]
    if unknown:
        raise ConfigError(f"unknown case(s) {', '.join(unknown)}; cases: {', '.join(table)}")
    rows = []
    for name in names:
        t0 = time.perf_counter()
        try:
            r = table[name](sizes)
        except Exception as exc:  # a crash is a finding, not the end of the campaign
            log.exception("case %s crashed", name)
            r = row(
                name, "?", "crashed", "-", "-", [f"{type(exc).__name__}: {exc}"], {}, sizes.long
            )
        r = replace(r, wall_s=round(time.perf_counter() - t0, 1))
        rows.append(r)
        if progress is not None:
            progress(r)
    return rows
