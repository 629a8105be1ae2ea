"""The formation figure for `sweep` and `simulate` (matplotlib, imported lazily)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from dcl_gcs.graph import measure
from dcl_gcs.metrics import align_rigid
from dcl_gcs.scenario import Scenario
from dcl_gcs.trials import TrialResult


def _axes(n: int):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 3.4), squeeze=False)
    return plt, fig, axes[0]


def plot_formation(scenario: Scenario, results: Sequence[TrialResult], out: str | Path) -> Path:
    """Truth beside each method's aligned estimate, graph edges drawn (the paper's Fig. 5)."""
    plt, fig, axes = _axes(1 + len(results))
    graph = measure(scenario, with_emitter=False)
    truth = scenario.truth_m
    panels: list[tuple[str, np.ndarray]] = [("ground truth", truth)]
    for r in results:
        label = f"{r.method}\nALE {r.ale:.2f}" if not r.diverged else f"{r.method}\ndiverged"
        est = truth * np.nan if r.diverged else align_rigid(truth, r.estimate_m)
        panels.append((label, est))
    pad = 0.15 * scenario.side_m
    for ax, (title, pos) in zip(axes, panels, strict=True):
        for i, j in zip(graph.edge_i, graph.edge_j, strict=True):
            ax.plot(pos[[i, j], 0], pos[[i, j], 1], color="0.8", lw=0.6, zorder=1)
        ax.scatter(pos[:, 0], pos[:, 1], s=18, color="tab:blue", zorder=2)
        if scenario.emitter is not None:
            e = scenario.emitter
            ax.scatter(
                pos[e, 0], pos[e, 1], s=80, marker="^", color="tab:red", zorder=3, label="UAV"
            )
        if pos is not truth:
            ax.scatter(
                truth[:, 0],
                truth[:, 1],
                s=10,
                facecolors="none",
                edgecolors="0.4",
                lw=0.6,
                zorder=0,
            )
        ax.set_title(title, fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlim(truth[:, 0].min() - pad, truth[:, 0].max() + pad)
        ax.set_ylim(truth[:, 1].min() - pad, truth[:, 1].max() + pad)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(
        f"{scenario.n_nodes} robots, R = {scenario.radius_m} m, noise {scenario.noise_std_m} m (seed {scenario.seed});"
        " estimates aligned to truth (hollow)",
        fontsize=9,
    )
    fig.tight_layout()
    path = Path(out)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
