"""Per-point summaries of the results table: what the figures draw and the report quotes."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from experiments.rows import ResultRow
from experiments.table import finite


@dataclass(frozen=True)
class Stat:
    """ALE over the seeds of one point: median and interquartile range; n finite runs."""

    median: float
    q25: float
    q75: float
    n: int
    diverged: int

    def text(self) -> str:
        if self.n == 0:
            return "all diverged"
        return f"{self.median:.2f} [IQR {self.q25:.2f}-{self.q75:.2f}]"


@dataclass(frozen=True)
class Series:
    """One method's curve in one panel: x (k,), and a Stat per x."""

    x: np.ndarray
    stats: tuple[Stat, ...]

    @property
    def median(self) -> np.ndarray:
        return np.array([s.median for s in self.stats])

    @property
    def q25(self) -> np.ndarray:
        return np.array([s.q25 for s in self.stats])

    @property
    def q75(self) -> np.ndarray:
        return np.array([s.q75 for s in self.stats])

    def at(self, x: float) -> Stat:
        k = int(np.argmin(np.abs(self.x - x)))
        return self.stats[k]


def stat_of(values: Sequence[float], diverged: int = 0) -> Stat:
    v = finite(values)
    if not v:
        return Stat(float("nan"), float("nan"), float("nan"), 0, diverged)
    q25, med, q75 = np.percentile(v, [25, 50, 75])
    return Stat(float(med), float(q25), float(q75), len(v), diverged)


def series(rows: Sequence[ResultRow], experiment: str) -> dict[str, dict[str, Series]]:
    """{panel: {method: Series}} of ALE for one experiment, panels and methods in table order."""
    groups: dict[tuple[str, str, float], list[ResultRow]] = defaultdict(list)
    for r in rows:
        if r.experiment == experiment:
            groups[(r.panel, r.method, r.x)].append(r)
    out: dict[str, dict[str, Series]] = {}
    by_curve: dict[tuple[str, str], list[tuple[float, Stat]]] = defaultdict(list)
    for (panel, method, x), rs in groups.items():
        st = stat_of([r.ale for r in rs], sum(r.diverged for r in rs))
        by_curve[(panel, method)].append((x, st))
    for (panel, method), pts in by_curve.items():
        pts.sort(key=lambda p: p[0])
        out.setdefault(panel, {})[method] = Series(
            np.array([p[0] for p in pts]), tuple(p[1] for p in pts)
        )
    return out
