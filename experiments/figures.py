"""One PNG per experiment, drawn from the results table: median line, interquartile band.

matplotlib is imported inside the functions (Agg backend), so importing this is cheap.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from dcl_gcs.scenario import ggr_threshold
from dcl_gcs.trials import TrialResult
from experiments.plan import Experiment, Point
from experiments.rows import BoundRow, PositionRow, ResultRow
from experiments.stats import Series, series
from experiments.work import scenario_of


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure_name(experiment: str) -> str:
    return f"fig_{experiment}.png"


def _colours(methods: list[str]) -> dict[str, Any]:
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    return {m: cmap(i % 10) for i, m in enumerate(methods)}


def _draw_series(ax: Any, curves: dict[str, Series], colours: dict[str, Any]) -> None:
    for method, s in curves.items():
        c = colours.get(method, "k")
        marker = "o" if s.x.size < 30 else None
        ax.plot(s.x, s.median, color=c, lw=1.6, marker=marker, ms=3, label=method)
        ax.fill_between(s.x, s.q25, s.q75, color=c, alpha=0.18, lw=0)


def plot_curves(
    exp: Experiment,
    rows: list[ResultRow],
    methods: list[str],
    out_dir: Path,
    bounds: list[BoundRow] | None = None,
    n_seeds: int = 0,
) -> Path:
    """The experiment's panels side by side, one line per method (median, IQR band)."""
    plt = _plt()
    panels = series(rows, exp.name)
    names = list(dict.fromkeys(p.panel for p in exp.points))
    fig, axes = plt.subplots(
        1, len(names), figsize=(max(4.6 * len(names), 6.4), 4.4), squeeze=False
    )
    colours = _colours(methods)
    for ax, panel in zip(axes[0], names, strict=True):
        curves = {m: panels.get(panel, {})[m] for m in methods if m in panels.get(panel, {})}
        _draw_series(ax, curves, colours)
        if exp.name == "sparsity":
            ax.set_yscale("symlog", linthresh=1.0)
        if exp.name == "configuration":
            ax.axvline(ggr_threshold(25), color="0.4", ls=":", lw=1)
            ax.text(ggr_threshold(25), ax.get_ylim()[1], " GGR", va="top", fontsize=8, color="0.3")
        if exp.name == "beta" and bounds:
            _draw_bounds(ax, [b for b in bounds if b.panel == panel])
        ax.set_title(panel, fontsize=10)
        ax.set_xlabel(exp.x_label)
        ax.set_ylabel("ALE (m, sum over ordered pairs)")
        ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(
        handles,
        labels,
        loc="lower center",
        ncol=min(len(labels), 3 * len(names)),
        fontsize=8,
        frameon=False,
    )
    fig.suptitle(f"{exp.title}: median and interquartile band over {n_seeds} seeds", fontsize=10)
    fig.tight_layout(rect=(0, 0.12 if len(names) == 1 else 0.07, 1, 1))
    path = out_dir / figure_name(exp.name)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _draw_bounds(ax: Any, bounds: list[BoundRow]) -> None:
    """Theorem 1's bounds (median over S1 edges) as vertical lines; off-scale ones noted."""
    lo_x, hi_x = ax.get_xlim()
    for b in bounds:
        for name, v, style in (("lower", b.median_lower, "--"), ("upper", b.median_upper, "-.")):
            if lo_x <= v <= hi_x:
                ax.axvline(v, color="k", ls=style, lw=1)
                ax.text(v, ax.get_ylim()[1], f" Thm 1 {name} {v:.2f}", va="top", fontsize=7)
            else:
                ax.annotate(
                    f"Thm 1 {name} bound {v:.2f} (off scale)",
                    xy=(0.02, 0.95 if name == "lower" else 0.88),
                    xycoords="axes fraction",
                    fontsize=7,
                )


def plot_formation_from_table(
    point: Point, positions: list[PositionRow], methods: list[str], seed: int, out_dir: Path
) -> Path:
    """The qualitative figure (truth, each method's aligned estimate) for one seed."""
    from experiments.formation_plot import plot_formation

    scenario = scenario_of(point, seed)
    results: list[TrialResult] = []
    for method in methods:
        mine = sorted(
            (p for p in positions if p.method == method and p.seed == seed),
            key=lambda p: p.node,
        )
        if not mine:
            continue
        est = np.array([[p.estimate_x_m, p.estimate_y_m] for p in mine], dtype=float)
        a = mine[0].ale
        results.append(TrialResult(method, seed, est, 0, a, float("nan"), not np.isfinite(a)))
    path = out_dir / figure_name("formation")
    plot_formation(scenario, results, path)
    return path
