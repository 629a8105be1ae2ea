"""`dcl-gcs simulate`'s results: each robot's localizability and std per run, the warnings
about robots not localized, the table, and the JSON of every run."""

from __future__ import annotations

from typing import Any

import numpy as np

from dcl_gcs.localizability import LOCALIZED, STATUSES
from dcl_gcs.trials import TrialResult, trial_quality

Status = dict[tuple[str, int], tuple[str, ...]]
Std = dict[tuple[str, int], list[float | None]]


def statuses(results: list[TrialResult], scenarios: list[Any], cfg: Any) -> tuple[Status, Std]:
    """(method, seed) -> each robot's localizability status, and its position std (m,
    None where the ranges do not bound it, or beyond trials.STD_MAX_ROBOTS robots); diverged
    runs left out."""
    by_seed = {s.seed: s for s in scenarios}
    status: Status = {}
    std: Std = {}
    for r in results:
        if r.diverged:
            continue
        loc, sd = trial_quality(by_seed[r.seed], r, cfg)
        status[(r.method, r.seed)] = loc.status
        std[(r.method, r.seed)] = [float(v) if np.isfinite(v) else None for v in sd]
    return status, std


def warnings(status: Status) -> list[str]:
    """One line per method whose runs have robots that are not localized."""
    lines = []
    for name in dict.fromkeys(m for m, _ in status):
        runs = {seed: st for (m, seed), st in status.items() if m == name}
        bad = {seed: st for seed, st in runs.items() if any(s != LOCALIZED for s in st)}
        if not bad:
            continue
        counts = {k: sum(st.count(k) for st in bad.values()) for k in STATUSES if k != LOCALIZED}
        what = ", ".join(f"{v} {k}" for k, v in counts.items() if v)
        first = min(bad)
        ids = [i for i, s in enumerate(bad[first]) if s != LOCALIZED][:8]
        lines.append(
            f"warning: {name}: {len(bad)} of {len(runs)} runs have robots not localized "
            f"({what}); seed {first}: robots {', '.join(map(str, ids))}"
        )
    return lines


def to_json(
    summary: dict[str, Any],
    results: list[TrialResult],
    scenarios: list[Any],
    status: Status | None = None,
    std: Std | None = None,
) -> dict[str, Any]:
    truth = {s.seed: s.truth_m for s in scenarios}
    status = status or {}
    std = std or {}
    return {
        "scenario": summary,
        "runs": [
            {
                "method": r.method,
                "seed": r.seed,
                "ale": None if r.diverged else r.ale,
                "rmse_m": None if r.diverged else r.rmse_m,
                "iterations": r.iterations,
                "diverged": r.diverged,
                "truth": truth[r.seed].tolist(),
                "estimate": r.estimate_m.tolist(),
                "status": list(status.get((r.method, r.seed), ())),
                "std_m": std.get((r.method, r.seed), []),
            }
            for r in results
        ],
    }


def table(results: list[TrialResult]) -> str:
    rows = ["method        median ALE   median RMSE (m)   diverged   runs"]
    for name in dict.fromkeys(r.method for r in results):
        mine = [r for r in results if r.method == name]
        ok = [r for r in mine if not r.diverged]
        ale = np.median([r.ale for r in ok]) if ok else float("nan")
        rmse = np.median([r.rmse_m for r in ok]) if ok else float("nan")
        rows.append(
            f"{name:<12} {ale:>11.3f}   {rmse:>15.4f}   {len(mine) - len(ok):>8}   {len(mine):>4}"
        )
    return "\n".join(rows)


def _errors(summary: dict[str, Any]) -> str:
    model = summary.get("errors")
    return f"{model} range errors" if model else f"noise {summary['noise_std_m']} m"


def describe(summary: dict[str, Any]) -> str:
    """One line: the scenario and the seeds of a run."""
    s = summary
    return (
        f"{s['formation']} of {s['robots']} robots, side {s['side_m']} m, R = {s['radius_m']} m "
        f"(GGR threshold {s['ggr_threshold_m']:.3f}), {_errors(s)}, UAV node {s['emitter']}, "
        f"{len(s['seeds'])} seeds"
    )
