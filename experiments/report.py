"""REPORT.md: each claim of the paper, whether this run supports it, and the numbers.

Verdicts compare DCL-Sparse with the paper's own comparators (baseline, emitter, s1); any
other registered method is listed beside them but does not change a verdict. Every number
is a median over seeds with its interquartile range, read from the results table.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dcl_gcs.methods import METHODS
from experiments.figures import figure_name
from experiments.plan import Plan
from experiments.rows import BoundRow, ResultRow
from experiments.stats import Series, Stat, series, stat_of

OURS = "dcl-sparse"
RIVALS = ("baseline", "emitter", "s1")
CONVERGED_ALE = 1.0  # below this (m, summed over 600 pairs for 25 robots) a run has no flip


@dataclass(frozen=True)
class Claim:
    title: str
    verdict: str  # "supported" | "partly supported" | "not supported" | "not evaluated"
    summary: str
    details: str
    figure: str | None = None


def _verdict(held: list[bool]) -> str:
    """supported where the claim held everywhere, partly where somewhere, else not."""
    return "supported" if all(held) else "partly supported" if any(held) else "not supported"


def _fmt(v: float) -> str:
    return "n/a" if not np.isfinite(v) else f"{v:.2f}"


def _table(panel: dict[str, Series], methods: list[str], x_label: str, fmt_x=_fmt) -> str:
    mine = [m for m in methods if m in panel]
    if not mine:
        return ""
    xs = panel[mine[0]].x
    head = f"| {x_label} | " + " | ".join(mine) + " |\n|" + "---|" * (len(mine) + 1) + "\n"
    body = ""
    for k, x in enumerate(xs):
        cells = [panel[m].stats[k].text() if k < len(panel[m].stats) else "" for m in mine]
        body += f"| {fmt_x(float(x))} | " + " | ".join(cells) + " |\n"
    return head + body


def _reduction(base: float, ours: float) -> float:
    """1 - ours/base; NaN when both have converged (ALE < CONVERGED_ALE: nothing to reduce)."""
    if not np.isfinite(base) or not np.isfinite(ours) or max(base, ours) < CONVERGED_ALE:
        return float("nan")
    if base < CONVERGED_ALE:
        return float("-inf")  # the other converged, we did not
    return 1.0 - ours / base


def _final(rows: list[ResultRow], experiment: str) -> list[ResultRow]:
    return [r for r in rows if r.experiment == experiment and r.is_final]


def claim_reduction(rows: list[ResultRow], methods: list[str]) -> Claim:
    title = "Up to 95% lower ALE than the baseline (sparsity figure)"
    final = _final(rows, "sparsity")
    if not final or OURS not in methods or "baseline" not in methods:
        return Claim(
            title, "not evaluated", "run `sweep sparsity` with baseline and dcl-sparse", ""
        )
    panels = series(final, "sparsity")
    lines, reds = [], []
    for panel, curves in panels.items():
        base, ours = curves["baseline"].stats[-1], curves[OURS].stats[-1]
        rivals = {m: curves[m].stats[-1].median for m in RIVALS if m in curves}
        best_rival = min(rivals, key=lambda m: rivals[m])
        red = _reduction(base.median, ours.median)
        red_best = _reduction(rivals[best_rival], ours.median)
        reds.append((red, panel))
        lines.append(
            f"| {panel} | {base.text()} | {ours.text()} | {_pct(red)} | {best_rival} {_fmt(rivals[best_rival])} | {_pct(red_best)} |"
        )
    valid = [(r, p) for r, p in reds if np.isfinite(r)]
    best, where = max(valid) if valid else (float("nan"), "-")
    verdict = (
        "supported" if best >= 0.95 else "partly supported" if best >= 0.5 else "not supported"
    )
    summary = f"largest reduction of the median final ALE: {_pct(best)} at {where}"
    whole = [m for m in methods if m in METHODS and not METHODS[m].batchable]
    note = (
        f" {', '.join(whole)} run trial by trial (not batchable), so the figure shows only "
        "their final ALE (a dot at the last iteration)."
        if whole
        else ""
    )
    details = (
        "Final ALE (median [IQR]) after the last iteration; reduction = 1 - dcl-sparse / other."
        + note
        + "\n\n"
        "| panel | baseline | dcl-sparse | reduction vs baseline | best paper rival | reduction vs it |\n"
        "|---|---|---|---|---|---|\n" + "\n".join(lines) + "\n"
    )
    return Claim(title, verdict, summary, details, figure_name("sparsity"))


def _pct(v: float) -> str:
    if v == float("-inf"):
        return "none (only the other converged)"
    return "n/a (both converged)" if not np.isfinite(v) else f"{100 * v:.0f}%"


def claim_beta(rows: list[ResultRow], bounds: list[BoundRow], methods: list[str]) -> Claim:
    title = "Theorem 1's bounds on beta: ALE stays low for beta inside them"
    panels = series(rows, "beta")
    if not panels or OURS not in methods:
        return Claim(title, "not evaluated", "run `sweep beta` with dcl-sparse", "")
    verdicts, lines, tables = [], [], []
    for panel, curves in panels.items():
        s = curves[OURS]
        k = int(np.nanargmin(s.median))
        best_beta, best = float(s.x[k]), s.stats[k]
        at_half = s.at(0.5)
        good = s.x[s.median <= best.median * 1.1 + 1e-6]
        b = next((x for x in bounds if x.panel == panel), None)
        lo, hi, f_lo, f_hi = (
            (
                float(b.median_lower),
                float(b.median_upper),
                float(b.feasible_lower),
                float(b.feasible_upper),
            )
            if b
            else (np.nan, np.nan, np.nan, np.nan)
        )
        inside = lo <= best_beta <= hi
        verdicts.append(inside)
        lines.append(
            f"| {panel} | {_fmt(lo)} - {_fmt(hi)} | {_fmt(f_lo)} - {_fmt(f_hi)}{' (empty)' if f_lo > f_hi else ''} "
            f"| {best_beta:.2f}: {best.text()} | {at_half.text()} | {_fmt(float(good.min()))} - {_fmt(float(good.max()))} |"
        )
        tables.append(f"**{panel}**\n\n" + _table(curves, methods, "beta"))
    verdict = _verdict(verdicts)
    summary = (
        "the best beta lies inside the median bounds in "
        f"{sum(verdicts)} of {len(verdicts)} panels; bounds (median over S1 edges) "
        + "; ".join(line.split("|")[2].strip() for line in lines)
    )
    details = (
        "Theorem 1 evaluated on each scenario's S1 edges with eta = 0.05 (the paper's value). "
        "The bounds are in the paper's raw gain units, while our beta is a fraction of a safe "
        "(curvature-normalised) step, so the comparison is only indicative.\n\n"
        "| panel | Thm 1 bounds (median lower - upper) | feasible for every edge | best beta: dcl-sparse ALE | ALE at beta = 0.5 | betas within 10% of best |\n"
        "|---|---|---|---|---|---|\n" + "\n".join(lines) + "\n\n" + "\n".join(tables)
    )
    return Claim(title, verdict, summary, details, figure_name("beta"))


def claim_uav(rows: list[ResultRow], methods: list[str]) -> Claim:
    title = "The UAV is best at the boundary (ALE falls as it moves out)"
    panels = series(rows, "uav-placement")
    users = [m for m in (OURS, "emitter") if m in methods]
    if not panels or not users:
        return Claim(title, "not evaluated", "run `sweep uav-placement` with dcl-sparse", "")
    lines, ok, tables = [], [], []
    for panel, curves in panels.items():
        for m in users:
            s = curves[m]
            med = s.median
            k = int(np.nanargmin(med))
            far_best = bool(med[-1] <= med[k] * 1.05 + 1e-6)
            rho = _spearman(s.x, med)
            if m == OURS:
                ok.append(far_best)
            lines.append(
                f"| {panel} | {m} | {s.stats[0].text()} at {s.x[0]:.3f} m | {s.stats[-1].text()} at {s.x[-1]:.3f} m "
                f"| {s.x[k]:.3f} m | {rho:+.2f} |"
            )
        tables.append(
            f"**{panel}**\n\n" + _table(curves, methods, "UAV distance (m)", lambda v: f"{v:.3f}")
        )
    verdict = _verdict(ok)
    summary = (
        f"dcl-sparse is best (within 5%) with the UAV farthest out in {sum(ok)} of {len(ok)} panels"
    )
    details = (
        "The UAV is a lattice node; one point per distinct distance from the centre. "
        "Spearman's rho of median ALE against distance (negative: ALE falls outwards).\n\n"
        "| panel | method | nearest the centre | farthest out | best placement | rho |\n"
        "|---|---|---|---|---|---|\n" + "\n".join(lines) + "\n\n" + "\n".join(tables)
    )
    return Claim(title, verdict, summary, details, figure_name("uav-placement"))


def _spearman(x: np.ndarray, y: np.ndarray) -> float:
    ok = np.isfinite(y)
    if ok.sum() < 3:
        return float("nan")
    rx = np.argsort(np.argsort(x[ok])).astype(float)
    ry = np.argsort(np.argsort(y[ok], kind="stable")).astype(float)
    if rx.std() == 0 or ry.std() == 0:
        return 0.0
    return float(np.corrcoef(rx, ry)[0, 1])


def claim_noise(rows: list[ResultRow], methods: list[str]) -> Claim:
    title = "Robust to range noise (std 0 to 0.3 m at R = 0.4)"
    panels = series(rows, "noise")
    if not panels or OURS not in methods or "baseline" not in methods:
        return Claim(title, "not evaluated", "run `sweep noise` with baseline and dcl-sparse", "")
    curves = next(iter(panels.values()))
    ours, base = curves[OURS], curves["baseline"]
    d_ours = float(np.nanmax(ours.median) - np.nanmin(ours.median))
    d_base = float(np.nanmax(base.median) - np.nanmin(base.median))
    below = bool(np.all(ours.median < base.median))
    verdict = (
        "supported"
        if below and d_ours < d_base
        else "partly supported"
        if below or d_ours < d_base
        else "not supported"
    )
    summary = (
        f"dcl-sparse {ours.stats[0].median:.1f} -> {ours.stats[-1].median:.1f} (spread {d_ours:.1f}), "
        f"baseline {base.stats[0].median:.1f} -> {base.stats[-1].median:.1f} (spread {d_base:.1f}); "
        f"dcl-sparse below baseline at every level: {'yes' if below else 'no'}"
    )
    details = (
        "Median ALE from the lowest to the highest noise; spread = max - min of the median "
        "over the noise levels. The paper reports the baseline going from about 150 to 225 "
        "and DCL-Sparse staying close to 0.\n\n"
        + _table(curves, methods, "noise std (m)", lambda v: f"{v:.3f}")
    )
    return Claim(title, verdict, summary, details, figure_name("noise"))


def claim_scalability(rows: list[ResultRow], methods: list[str]) -> Claim:
    title = "Scales with the number of robots (lowest ALE as the swarm grows)"
    panels = series(rows, "robots")
    rivals = [m for m in RIVALS if m in methods]
    if not panels or OURS not in methods or not rivals:
        return Claim(title, "not evaluated", "run `sweep robots` with dcl-sparse and a rival", "")
    curves = next(iter(panels.values()))
    ours = curves[OURS]
    wins = []
    for k, n in enumerate(ours.x):
        best_rival = min(curves[m].stats[k].median for m in rivals)
        if n >= 25:
            wins.append((int(n), bool(ours.stats[k].median <= best_rival + 1e-6)))
    n_win = sum(w for _, w in wins)
    verdict = _verdict([w for _, w in wins])
    lost = [str(n) for n, w in wins if not w]
    summary = (
        f"dcl-sparse has the lowest median ALE of the paper's methods at {n_win} of {len(wins)} "
        f"counts from 25 robots up" + (f" (not at {', '.join(lost)})" if lost else "")
    )
    details = _table(curves, methods, "robots", lambda v: f"{v:.0f}")
    return Claim(title, verdict, summary, details, figure_name("robots"))


def claim_configuration(rows: list[ResultRow], methods: list[str]) -> Claim:
    title = "Lower ALE than the other methods for square and random formations"
    panels = series(rows, "configuration")
    rivals = [m for m in RIVALS if m in methods]
    if not panels or OURS not in methods or not rivals:
        return Claim(title, "not evaluated", "run `sweep configuration`", "")
    ok, parts, tables = [], [], []
    for panel, curves in panels.items():
        means = {m: float(np.nanmean(curves[m].median)) for m in [OURS, *rivals]}
        best = min(means, key=lambda m: means[m])
        ok.append(best == OURS)
        parts.append(
            f"{panel}: mean over R of median ALE dcl-sparse {means[OURS]:.1f}, best rival "
            f"{min(rivals, key=lambda m: means[m])} {min(means[m] for m in rivals):.1f}"
        )
        tables.append(f"**{panel}**\n\n" + _table(curves, methods, "R (m)"))
    verdict = _verdict(ok)
    return Claim(title, verdict, "; ".join(parts), "\n".join(tables), figure_name("configuration"))


def claim_formation(rows: list[ResultRow], methods: list[str]) -> Claim:
    title = "Qualitative: DCL-Sparse shows no flipping at R = 0.4"
    final = [r for r in rows if r.experiment == "formation"]
    if not final or OURS not in methods:
        return Claim(title, "not evaluated", "run `sweep formation`", "")
    lines, conv = [], {}
    for m in methods:
        mine = [r for r in final if r.method == m]
        st: Stat = stat_of([r.ale for r in mine], sum(r.diverged for r in mine))
        conv[m] = float(np.mean([r.ale < CONVERGED_ALE for r in mine]))
        lines.append(f"| {m} | {st.text()} | {100 * conv[m]:.0f}% |")
    rival_conv = max((conv[m] for m in RIVALS if m in conv), default=0.0)
    verdict = (
        "supported"
        if conv[OURS] >= 0.95
        else "partly supported"
        if conv[OURS] > rival_conv
        else "not supported"
    )
    summary = (
        f"dcl-sparse reaches ALE < {CONVERGED_ALE:g} (no flip) in {100 * conv[OURS]:.0f}% of seeds, "
        f"the best paper rival in {100 * rival_conv:.0f}%"
    )
    details = (
        "The figure shows the seed whose dcl-sparse ALE is the median (a representative run, "
        "not the best one).\n\n"
        f"| method | final ALE | seeds with ALE < {CONVERGED_ALE:g} |\n|---|---|---|\n"
        + "\n".join(lines)
        + "\n"
    )
    return Claim(title, verdict, summary, details, figure_name("formation"))


def build_claims(rows: list[ResultRow], bounds: list[BoundRow], methods: list[str]) -> list[Claim]:
    makers: list[Callable[[], Claim]] = [
        lambda: claim_reduction(rows, methods),
        lambda: claim_beta(rows, bounds, methods),
        lambda: claim_uav(rows, methods),
        lambda: claim_noise(rows, methods),
        lambda: claim_scalability(rows, methods),
        lambda: claim_configuration(rows, methods),
        lambda: claim_formation(rows, methods),
    ]
    return [make() for make in makers]


def render(plan: Plan, claims: list[Claim], run_info: dict[str, object], figures: list[str]) -> str:
    """The Markdown text of the report."""
    out = ["# DCL-Sparse reproduced: sweep report", ""]
    out.append(
        f"{len(plan.seeds)} seeds ({plan.seeds[0]}-{plan.seeds[-1]}) per point, {plan.iterations} "
        f"iterations, alpha = {plan.alpha}, beta = 0.5 unless swept; methods: {', '.join(plan.methods)}. "
        f"Experiments: {', '.join(e.name for e in plan.experiments)}{' (quick)' if plan.quick else ''}."
    )
    out.append("")
    out.append(
        "Run: " + ", ".join(f"{k} {v}" for k, v in run_info.items()) + ". "
        "ALE is the paper's: the sum over ordered pairs of | |x_i - x_j| - |xhat_i - xhat_j| | "
        "(600 terms for 25 robots). Numbers are medians over seeds with [interquartile range]."
    )
    out += ["", "## Verdicts", "", "| claim | verdict | numbers |", "|---|---|---|"]
    for c in claims:
        out.append(f"| {c.title} | **{c.verdict}** | {c.summary} |")
    for c in claims:
        out += ["", f"## {c.title}", "", f"**{c.verdict}**: {c.summary}.", ""]
        if c.figure and c.figure in figures:
            out += [f"![{c.title}]({c.figure})", ""]
        out.append(c.details)
    out += [
        "",
        "## Choices the paper leaves open",
        "",
        "- Formations fill the unit square (side 1.0 m), where the GGR threshold "
        "2*sqrt(2)*sqrt(log10(n)/n) holds (0.669 for 25 robots).",
        "- The UAV is one node of the swarm (the lattice corner unless moved); it ranges to every "
        "robot in the emitter methods. The placement experiment moves it over the lattice nodes.",
        "- Gains are fractions of a curvature-normalised safe step (see `dcl_gcs/solver.py`); "
        "updates are synchronous; each trial starts from its seed's uniform random estimates.",
        "- Range noise: one Gaussian draw per pair, shared by both ends, clipped at 0.",
        "- The beta experiment is noise-free at R = 0.4; Theorem 1 uses eta = 0.05.",
        "",
        "Tables: `results.csv` (every parameter, seed and figure value), `positions.csv` "
        "(formation estimates), `theorem_bounds.csv`.",
    ]
    return "\n".join(out) + "\n"


def write_report(
    path: Path,
    plan: Plan,
    rows: list[ResultRow],
    bounds: list[BoundRow],
    run_info: dict[str, object],
    figures: list[str],
) -> list[Claim]:
    claims = build_claims(rows, bounds, list(plan.methods))
    path.write_text(render(plan, claims, run_info, figures))
    return claims
