"""PNG figures of an analysis (matplotlib, imported lazily, Agg backend)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from logs.analysis import FileAnalysis, RunAnalysis


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _runs(files: list[FileAnalysis]) -> list[RunAnalysis]:
    return [r for f in files for r in f.runs]


def _finish_time_plot(plt: Any, fig: Any, ax: Any, out: Path, ylabel: str, title: str) -> Path:
    """Log y, time x, grid, legend; saved to `out` and closed."""
    ax.set_yscale("log")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_ale(files: list[FileAnalysis], out: Path) -> Path:
    """ALE over time, one line per (file, method); log scale."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    for r in _runs(files):
        ax.plot(r.t_s, r.ale, lw=1.2, label=r.label)
    return _finish_time_plot(
        plt, fig, ax, out, "ALE (m, sum over ordered pairs)", "Average localization error over time"
    )


def plot_rmse(files: list[FileAnalysis], out: Path) -> Path:
    """Aligned RMSE over time with each file's CRLB as a dashed line."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    for r in _runs(files):
        (line,) = ax.plot(r.t_s, r.rmse_m, lw=1.2, label=r.label)
        if r.crlb_rmse_m is not None and r.crlb_rmse_m > 0 and r.t_s.size:
            ax.axhline(
                r.crlb_rmse_m, ls="--", lw=1.0, color=line.get_color(), label=f"CRLB {r.path.stem}"
            )
    return _finish_time_plot(
        plt, fig, ax, out, "aligned RMSE (m)", "Aligned RMSE over time (dashed: Cramér–Rao bound)"
    )


def plot_per_robot(files: list[FileAnalysis], out: Path, flip_error_m: float) -> Path:
    """Final aligned error per robot, grouped bars per run; the flip threshold dotted."""
    plt = _plt()
    runs = [r for r in _runs(files) if r.per_robot_error_m]
    ids = sorted({rid for r in runs for rid in r.per_robot_error_m})
    fig, ax = plt.subplots(figsize=(max(6, 0.35 * len(ids) * max(1, len(runs))), 4))
    width = 0.8 / max(1, len(runs))
    x = np.arange(len(ids))
    for k, r in enumerate(runs):
        vals = [r.per_robot_error_m.get(rid, np.nan) for rid in ids]
        ax.bar(x + k * width - 0.4 + width / 2, vals, width, label=r.label)
    ax.axhline(flip_error_m, ls=":", color="k", lw=1.0, label="flip threshold")
    ax.set_xticks(x, [str(i) for i in ids], fontsize=7)
    ax.set_xlabel("robot id")
    ax.set_ylabel("final aligned error (m)")
    ax.set_title("Per-robot error at the last estimate")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
