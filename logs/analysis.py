"""Offline analysis of recorded sessions that carry ground truth.

For each (file, method) run: ALE (the paper's sum over ordered pairs) and aligned RMSE over
time, the final per-robot aligned error, the anchor-free CRLB on the recorded ranges'
graph, time to converge, flipped robots; per file: link statistics from /stats.

Truth at an estimate's time is each robot's latest TruthSample at or before it (or its first
sample, for a static swarm whose truth arrives just after the first tick). Robots without
truth are left out of that estimate's figures; an estimate with fewer than 3 is skipped.
"""

from __future__ import annotations

import binascii
import logging
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dcl_gcs.graph import RangeGraph
from dcl_gcs.metrics import ale, aligned_errors, crlb_rmse
from logs import schemas as s
from logs.errors import LogError
from logs.reader import open_session
from logs.replay_source import RecordedEstimate, decode_estimate

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class AnalysisOptions:
    """converge_pair_error_m: converged once the mean pair-distance error ALE / (n(n-1))
    stays below this; flip_error_m: a robot whose final aligned error exceeds this is
    counted as flipped (folded over)."""

    converge_pair_error_m: float = 0.02
    flip_error_m: float = 0.1
    progress: bool = True

    def __post_init__(self) -> None:
        if not (self.converge_pair_error_m > 0 and math.isfinite(self.converge_pair_error_m)):
            raise LogError(f"converge threshold must be positive, got {self.converge_pair_error_m}")
        if not (self.flip_error_m > 0 and math.isfinite(self.flip_error_m)):
            raise LogError(f"flip threshold must be positive, got {self.flip_error_m}")


@dataclass(frozen=True)
class RunAnalysis:
    """One method's estimates in one file. t_s, ale, rmse_m, n_robots: (k,) per scored
    estimate, t_s from the session's first message."""

    path: Path
    method: str
    t_s: np.ndarray
    ale: np.ndarray
    rmse_m: np.ndarray
    n_robots: np.ndarray
    per_robot_error_m: dict[int, float]
    flipped: tuple[int, ...]
    converge_s: float | None
    crlb_rmse_m: float | None
    estimates: int

    @property
    def label(self) -> str:
        return f"{self.path.stem} [{self.method}]"

    @property
    def final_ale(self) -> float:
        return float(self.ale[-1]) if self.ale.size else math.nan

    @property
    def final_rmse_m(self) -> float:
        return float(self.rmse_m[-1]) if self.rmse_m.size else math.nan

    def figures(self) -> dict[str, Any]:
        """JSON-ready headline figures (what the golden test pins)."""
        return {
            "file": self.path.name,
            "method": self.method,
            "estimates": self.estimates,
            "scored": int(self.t_s.size),
            "final_ale": self.final_ale,
            "final_rmse_m": self.final_rmse_m,
            "mean_ale": float(self.ale.mean()) if self.ale.size else math.nan,
            "crlb_rmse_m": self.crlb_rmse_m,
            "converge_s": self.converge_s,
            "flipped": list(self.flipped),
            "per_robot_error_m": {str(k): v for k, v in self.per_robot_error_m.items()},
        }


@dataclass(frozen=True)
class FileAnalysis:
    """A file's runs, its link statistics (last /stats, flattened) and what was read."""

    path: Path
    runs: list[RunAnalysis]
    link_stats: dict[str, float]
    duration_s: float
    truncated: bool
    has_truth: bool
    messages: int
    notes: list[str] = field(default_factory=list)


class _Truth:
    """Per-robot truth over time: robot -> ((k,) t_ns, (k, 2) position_m)."""

    def __init__(self, samples: dict[int, list[tuple[int, float, float]]]) -> None:
        self._t: dict[int, np.ndarray] = {}
        self._p: dict[int, np.ndarray] = {}
        for rid, rows in samples.items():
            rows.sort(key=lambda r: r[0])
            arr = np.asarray(rows, dtype=np.float64)
            self._t[rid] = np.asarray([r[0] for r in rows], dtype=np.int64)
            self._p[rid] = arr[:, 1:3]

    def __bool__(self) -> bool:
        return bool(self._t)

    def at(self, rid: int, t_ns: int) -> np.ndarray | None:
        ts = self._t.get(rid)
        if ts is None:
            return None
        k = max(int(np.searchsorted(ts, t_ns, side="right")) - 1, 0)
        return self._p[rid][k]


def _flatten(prefix: str, obj: Any, out: dict[str, float]) -> None:
    if isinstance(obj, dict):
        for k, v in obj.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    elif isinstance(obj, int | float):  # bool included
        out[prefix] = float(obj)


def _score(est: RecordedEstimate, truth: _Truth) -> tuple[list[int], np.ndarray, np.ndarray] | None:
    """(ids, (m, 2) truth, (m, 2) estimate) of the robots with truth, or None if < 3."""
    ids, rows, keep = [], [], []
    for k, rid in enumerate(est.robot_ids):
        p = truth.at(rid, est.t_ns)
        if p is not None:
            ids.append(rid)
            rows.append(p)
            keep.append(k)
    if len(ids) < 3:
        return None
    return ids, np.asarray(rows), est.position_m[keep]


def _converge_time(t_s: np.ndarray, pair_err: np.ndarray, threshold: float) -> float | None:
    """First time after which the mean pair error stays below `threshold` (None: never)."""
    above = np.flatnonzero(~(pair_err < threshold))
    if above.size == 0:
        return float(t_s[0]) if t_s.size else None
    k = int(above[-1]) + 1
    return float(t_s[k]) if k < t_s.size else None


def _crlb(
    ranges: dict[tuple[int, int], float], stds: list[float], truth: _Truth, t_ns: int
) -> float | None:
    """CRLB per-robot RMSE on the graph of every pair ranged in the session (median std)."""
    if not ranges:
        return None
    ids = sorted({r for pair in ranges for r in pair})
    pos = [truth.at(r, t_ns) for r in ids]
    known = [r for r, p in zip(ids, pos, strict=True) if p is not None]
    if len(known) < 3:
        return None
    index = {r: k for k, r in enumerate(known)}
    truth_m = np.asarray([truth.at(r, t_ns) for r in known])
    pairs = [(index[a], index[b]) for a, b in ranges if a in index and b in index]
    pairs = [(i, j) for i, j in pairs if np.linalg.norm(truth_m[i] - truth_m[j]) > 0]
    if not pairs:
        return None
    ei = np.asarray([min(p) for p in pairs], dtype=np.int64)
    ej = np.asarray([max(p) for p in pairs], dtype=np.int64)
    z = np.asarray([ranges[(known[i], known[j])] for i, j in zip(ei, ej, strict=True)])
    graph = RangeGraph(len(known), ei, ej, z, np.zeros(len(pairs), dtype=bool))
    std = float(np.median(stds)) if stds else 0.0
    return crlb_rmse(truth_m, graph, std)


def analyze_file(path: str | Path, options: AnalysisOptions | None = None) -> FileAnalysis:
    """Read one session and score every estimate against the recorded truth."""
    opts = options or AnalysisOptions()
    session = open_session(path)
    estimates: list[RecordedEstimate] = []
    truth_rows: dict[int, list[tuple[int, float, float]]] = {}
    ranges: dict[tuple[int, int], float] = {}
    stds: list[float] = []
    last_stats: dict[str, Any] = {}
    first_ns, last_ns, n = -1, -1, 0
    from tqdm import tqdm

    bar = tqdm(
        total=session.message_count,
        desc=Path(path).name,
        unit="msg",
        unit_scale=True,
        file=sys.stderr,
        disable=not opts.progress,
        delay=1.0,
        leave=False,
    )
    topics = (s.ESTIMATES, s.TRUTH, s.RANGES, s.STATS)
    try:
        for m in session.messages(topics, progress=bar.update):
            n += 1
            first_ns = m.log_time_ns if first_ns < 0 else min(first_ns, m.log_time_ns)
            last_ns = max(last_ns, m.log_time_ns)
            p = m.payload
            try:
                if m.topic == s.ESTIMATES:
                    estimates.append(decode_estimate(p))
                elif m.topic == s.TRUTH:
                    rid = int(p["robot_id"])
                    truth_rows.setdefault(rid, []).append(
                        (int(p["t_ns"]), float(p["x_m"]), float(p["y_m"]))
                    )
                elif m.topic == s.RANGES:
                    for r in s.decode_ranges(p):
                        a, b = r.source_id, r.target_id
                        if a != b and math.isfinite(r.range_m):
                            ranges[(min(a, b), max(a, b))] = r.range_m
                            if r.std_m > 0:
                                stds.append(r.std_m)
                elif m.topic == s.STATS and isinstance(p.get("stats"), dict):
                    last_stats = p["stats"]
            except (KeyError, TypeError, ValueError, binascii.Error) as exc:
                raise LogError(
                    f"{path}: message {m.seq} on {m.topic} is malformed ({exc!r})"
                ) from None
    finally:
        bar.close()
    truth = _Truth(truth_rows)
    notes: list[str] = []
    if session.truncated:
        notes.append(f"file is cut: {session.damage}; analysed every complete message")
    if not truth:
        notes.append("no ground truth (/truth) in this file: accuracy figures need truth")
    if not estimates:
        notes.append("no estimates (/estimates) in this file")
    t0 = first_ns if first_ns >= 0 else 0
    crlb = _crlb(ranges, stds, truth, estimates[-1].t_ns) if truth and estimates else None
    runs = (
        [
            _run(
                Path(path),
                method,
                [e for e in estimates if e.method == method],
                truth,
                t0,
                crlb,
                opts,
            )
            for method in dict.fromkeys(e.method for e in estimates)
        ]
        if truth
        else []
    )
    stats: dict[str, float] = {}
    _flatten("", last_stats, stats)
    return FileAnalysis(
        path=Path(path),
        runs=runs,
        link_stats=stats,
        duration_s=(last_ns - first_ns) / 1e9 if first_ns >= 0 else 0.0,
        truncated=session.truncated,
        has_truth=bool(truth),
        messages=n,
        notes=notes,
    )


def _run(
    path: Path,
    method: str,
    ests: list[RecordedEstimate],
    truth: _Truth,
    t0_ns: int,
    crlb: float | None,
    opts: AnalysisOptions,
) -> RunAnalysis:
    t_s, ales, rmses, counts, pair_err = [], [], [], [], []
    final: tuple[list[int], np.ndarray] | None = None
    for est in ests:
        scored = _score(est, truth)
        if scored is None:
            continue
        ids, tru, pos = scored
        n = len(ids)
        errs = aligned_errors(tru, pos)
        a = ale(tru, pos)
        t_s.append((est.t_ns - t0_ns) / 1e9)
        ales.append(a)
        rmses.append(float(np.sqrt(np.mean(errs * errs))))
        counts.append(n)
        pair_err.append(a / (n * (n - 1)))
        final = (ids, errs)
    per_robot = {rid: float(e) for rid, e in zip(*final, strict=True)} if final else {}
    t_arr = np.asarray(t_s, dtype=np.float64)
    return RunAnalysis(
        path=path,
        method=method,
        t_s=t_arr,
        ale=np.asarray(ales, dtype=np.float64),
        rmse_m=np.asarray(rmses, dtype=np.float64),
        n_robots=np.asarray(counts, dtype=np.int64),
        per_robot_error_m=per_robot,
        flipped=tuple(sorted(r for r, e in per_robot.items() if e > opts.flip_error_m)),
        converge_s=_converge_time(t_arr, np.asarray(pair_err), opts.converge_pair_error_m),
        crlb_rmse_m=crlb,
        estimates=len(ests),
    )


def analyze(
    paths: Sequence[str | Path], options: AnalysisOptions | None = None
) -> list[FileAnalysis]:
    """Analyse several files (side by side in the report)."""
    if not paths:
        raise LogError("no session file given")
    return [analyze_file(p, options) for p in paths]
