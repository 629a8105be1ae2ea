"""The Markdown report of an analysis, with its PNG figures beside it."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from logs.analysis import AnalysisOptions, FileAnalysis


def _f(x: float | None, fmt: str = ".4g") -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return format(x, fmt)


def figures(files: list[FileAnalysis]) -> dict[str, Any]:
    """JSON-ready figures of every file and run."""
    return {
        "files": [
            {
                "file": f.path.name,
                "duration_s": f.duration_s,
                "truncated": f.truncated,
                "has_truth": f.has_truth,
                "link_stats": f.link_stats,
                "notes": f.notes,
                "runs": [r.figures() for r in f.runs],
            }
            for f in files
        ]
    }


def markdown(files: list[FileAnalysis], opts: AnalysisOptions, plots: list[Path]) -> str:
    lines = [
        "# dcl-gcs session analysis",
        "",
        f"Converged: mean pair-distance error ALE/(n(n-1)) stays below {opts.converge_pair_error_m} m. "
        f"Flipped: final aligned error above {opts.flip_error_m} m. CRLB: anchor-free bound on "
        "per-robot RMSE over every pair ranged in the session, median reported std.",
        "",
        "| file | method | estimates | final ALE | final RMSE (m) | CRLB (m) | converged at (s) | flipped |",
        "|---|---|---:|---:|---:|---:|---:|---|",
    ]
    for f in files:
        for r in f.runs:
            lines.append(
                f"| {f.path.name} | {r.method} | {r.estimates} | {_f(r.final_ale)} | "
                f"{_f(r.final_rmse_m)} | {_f(r.crlb_rmse_m)} | {_f(r.converge_s, '.2f')} | "
                f"{', '.join(map(str, r.flipped)) or 'none'} |"
            )
        if not f.runs:
            lines.append(f"| {f.path.name} | - | - | - | - | - | - | - |")
    lines.append("")
    for f in files:
        lines += [f"## {f.path.name}", ""]
        lines.append(
            f"{f.duration_s:.2f} s, {f.messages} messages read"
            + (" (file is cut)" if f.truncated else "")
        )
        lines.append("")
        for note in f.notes:
            lines.append(f"- {note}")
        if f.notes:
            lines.append("")
        for r in f.runs:
            lines += [
                f"### {r.method}: per-robot final error",
                "",
                "| robot | error (m) |",
                "|---:|---:|",
            ]
            lines += [f"| {rid} | {e:.4g} |" for rid, e in sorted(r.per_robot_error_m.items())]
            lines.append("")
        if f.link_stats:
            lines += [
                "### link and vehicle statistics (last /stats)",
                "",
                "| key | value |",
                "|---|---:|",
            ]
            lines += [f"| {k} | {v:g} |" for k, v in f.link_stats.items()]
            lines.append("")
    for p in plots:
        lines += [f"![{p.stem}]({p.name})", ""]
    return "\n".join(lines)


def write_report(files: list[FileAnalysis], opts: AnalysisOptions, out_dir: Path) -> list[Path]:
    """report.md, figures.json and the PNGs into `out_dir`; returns the written paths."""
    from logs.plots import plot_ale, plot_per_robot, plot_rmse

    out_dir.mkdir(parents=True, exist_ok=True)
    plots: list[Path] = []
    if any(f.runs for f in files):
        plots = [
            plot_ale(files, out_dir / "ale_over_time.png"),
            plot_rmse(files, out_dir / "rmse_over_time.png"),
            plot_per_robot(files, out_dir / "per_robot_error.png", opts.flip_error_m),
        ]
    md = out_dir / "report.md"
    md.write_text(markdown(files, opts, plots))
    js = out_dir / "figures.json"
    js.write_text(json.dumps(figures(files), indent=2) + "\n")
    return [md, js, *plots]
