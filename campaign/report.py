"""One row per campaign case, and the Markdown table of docs/RELIABILITY.md."""

from __future__ import annotations

import platform
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any


@dataclass(frozen=True)
class Row:
    """case: short name (`--only` takes it); done: what was done; amount: how much (frames,
    clients, minutes); lost: what was lost (should be nothing); ok: every check held;
    command: what reproduces it; checks: the failed checks (empty when ok); figures: the
    measured numbers (JSON-ready)."""

    case: str
    group: str
    done: str
    amount: str
    lost: str
    ok: bool
    command: str
    checks: tuple[str, ...] = ()
    figures: dict[str, Any] = field(default_factory=dict)
    wall_s: float = 0.0


def row(
    case: str,
    group: str,
    done: str,
    amount: str,
    lost: str,
    failed: Sequence[str],
    figures: dict[str, Any],
    long: bool,
) -> Row:
    """A Row whose ok is `not failed` and whose command is `python -m campaign --only case`."""
    cmd = f"python -m campaign --only {case}" + (" --long" if long else "")
    return Row(case, group, done, amount, lost, not failed, cmd, tuple(failed), figures)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def render_table(rows: Sequence[Row]) -> str:
    lines = [
        "| case | what was done | how much | lost | result | reproduce |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        result = "pass" if r.ok else "FAIL: " + "; ".join(r.checks)
        lines.append(
            "| "
            + " | ".join(
                _cell(c) for c in (r.case, r.done, r.amount, r.lost, result, f"`{r.command}`")
            )
            + " |"
        )
    return "\n".join(lines)


def render_report(rows: Sequence[Row], long: bool, wall_s: float, intro: str = "") -> str:
    """The whole RELIABILITY.md section of one run (title, how it ran, the table)."""
    when = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    size = "`--long` (the issue's full sizes)" if long else "default (CI sizes)"
    passed = sum(r.ok for r in rows)
    head = [
        f"## Campaign run: {size}",
        "",
        f"{when}, Python {platform.python_version()}, {platform.machine()}, "
        f"{len(rows)} cases, {passed} passed, wall {wall_s:.0f} s. "
        f"Reproduce all: `python -m campaign{' --long' if long else ''}` (from a source checkout).",
        "",
    ]
    return "\n".join([*([intro, ""] if intro else []), *head, render_table(rows), ""])
