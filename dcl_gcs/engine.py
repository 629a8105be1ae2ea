"""The incremental engine: the latest range of each edge in, warm-started estimates out.

The service and replay drive the same `Localizer` with the same calls; given the same
sequence of calls it returns bit-identical estimates (time is whatever the caller passes,
never the wall clock, and every random draw comes from the engine's own seeded stream).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np

from dcl_gcs.edges import MAX_ID, EdgeStore
from dcl_gcs.errors import ConfigError, DivergenceError, UnknownRobotError
from dcl_gcs.events import MAX_RANGE_M, Estimate, RangeColumns, RangeReport
from dcl_gcs.graph import RangeGraph, S1Cache
from dcl_gcs.localizability import (
    LOCALIZED,
    TOLERANCE_SIGMAS,
    assess_problem,
    mark_uncertain,
    warm_up,
)
from dcl_gcs.methods import build_problem, get_method
from dcl_gcs.solver import Problem, SolverConfig, SolveResult
from dcl_gcs.staggered_status import StaggeredStatus, advance_status
from dcl_gcs.uncertainty import robot_std

log = logging.getLogger(__name__)

MAX_EDGE_TTL_S = 3600.0  # an edge unheard for an hour is not a measurement of now
MAX_ITERATIONS_PER_TICK = 1000  # the most one tick may ask (it is cut at its time budget)
STATUS_EVERY = 10  # ticks between status assessments of an unchanged graph
STATUS_LAZY_FROM = 2000  # robots from which the status is assessed a slice a tick
MAX_STD_ROBOTS = 150  # per-robot std (dense Fisher information, ~15 ms) up to this many robots
BATCH_ARRAYS_FROM = 16  # add_ranges checks a batch with arrays from this many reports
MAX_PENDING_REPORTS = 200_000  # reports waiting for a read are landed beyond this many


@dataclass(frozen=True)
class EngineConfig:
    """method: a registered method name; radius_m: the sensing radius (S1 gate, and the
    length below which a UAV's range counts as an ordinary unit-disk edge); edge_ttl_s: an
    edge not heard from for this long is dropped; init_span_m: new robots start uniform in
    [0, init_span_m]^2."""

    method: str = "dcl-sparse"
    solver: SolverConfig = field(default_factory=lambda: SolverConfig(iterations=20))
    radius_m: float = 0.4
    edge_ttl_s: float = 5.0
    init_span_m: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        get_method(self.method)
        if not self.radius_m > 0:
            raise ConfigError(f"radius must be positive, got {self.radius_m}")
        if not 0 < self.edge_ttl_s <= MAX_EDGE_TTL_S:
            raise ConfigError(
                f"edge TTL must be in (0, {MAX_EDGE_TTL_S:g}] s, got {self.edge_ttl_s}"
            )
        if not self.init_span_m > 0:
            raise ConfigError(f"init span must be positive, got {self.init_span_m}")

    def changed(self, changes: Mapping[str, Any]) -> EngineConfig:
        """This config with any of method, alpha, beta, radius_m, edge_ttl_s, seed replaced
        (other keys are ignored); validated like a new one."""
        solver = replace(
            self.solver,
            alpha=changes.get("alpha", self.solver.alpha),
            beta=changes.get("beta", self.solver.beta),
        )
        keep = {k: changes[k] for k in ("method", "radius_m", "edge_ttl_s", "seed") if k in changes}
        return replace(self, solver=solver, **keep)


def check_iterations(n: int) -> int:
    """n, if it is a number of iterations a tick may ask for; else a ConfigError."""
    if not 1 <= n <= MAX_ITERATIONS_PER_TICK:
        raise ConfigError(f"iterations per tick must be in 1..{MAX_ITERATIONS_PER_TICK}, got {n}")
    return n


def engine_config_to_dict(cfg: EngineConfig) -> dict[str, Any]:
    """A plain, JSON-ready mapping (what recordings hold)."""
    return asdict(cfg)


def engine_config_from_dict(d: Mapping[str, Any]) -> EngineConfig:
    """The config a mapping describes; keys that are not engine fields (the session's
    `iterations_per_tick`, `chunk_iterations`) are ignored, missing ones take defaults."""
    names = {f for f in EngineConfig.__dataclass_fields__ if f != "solver"}
    solver = SolverConfig.from_dict(dict(d.get("solver") or {}))
    return EngineConfig(solver=solver, **{k: v for k, v in d.items() if k in names})


def _warm_up(method: str) -> None:
    """Import the method's solver and the status tests' libraries now (the registry and
    the engine import without scipy, so `--help` is fast): the first tick stays on time."""
    get_method(method).solve  # noqa: B018  # resolving the solver imports its module
    warm_up()


@dataclass(frozen=True)
class EdgeView:
    """An edge as the engine holds it: ids a < b, latest range, its age at `now_ns`."""

    a: int
    b: int
    range_m: float
    std_m: float
    age_s: float


@dataclass(frozen=True, eq=False)
class EdgeTable:
    """The engine's edges at `now_ns`, as arrays copied at that moment (safe to read from any
    thread): a < b (m,) int64 robot ids, range_m, std_m (m,) m, t_ns (m,) of the latest
    report. `views` builds the EdgeViews when first read, so a tick that
    nobody looks at costs no object per edge."""

    now_ns: int
    a: np.ndarray
    b: np.ndarray
    range_m: np.ndarray
    std_m: np.ndarray
    t_ns: np.ndarray

    def __len__(self) -> int:
        return int(self.a.size)

    @classmethod
    def of(cls, store: EdgeStore, now_ns: int) -> EdgeTable:
        return cls(
            now_ns, store.a, store.b, store.range_m.copy(), store.std_m.copy(), store.t_ns.copy()
        )

    @cached_property
    def views(self) -> tuple[EdgeView, ...]:
        now = self.now_ns
        return tuple(
            EdgeView(a, b, z, s, (now - t) / 1e9)
            for a, b, z, s, t in zip(
                self.a.tolist(),
                self.b.tolist(),
                self.range_m.tolist(),
                self.std_m.tolist(),
                self.t_ns.tolist(),
                strict=True,
            )
        )


def _check(report: RangeReport) -> None:
    why = report.problem()
    if why is not None:
        raise ConfigError(f"unusable range report ({why}): {report}")
    _check_ids(report)


def _check_ids(report: RangeReport) -> None:
    if not (0 <= report.source_id <= MAX_ID and 0 <= report.target_id <= MAX_ID):
        raise ConfigError(f"robot ids must be in 0..{MAX_ID}: {report}")


class Localizer:
    """Holds robots, the latest measurement per edge, and the current estimates."""

    def __init__(self, config: EngineConfig | None = None) -> None:
        self.config = config or EngineConfig()
        self.reset()
        _warm_up(self.config.method)

    def reset(self) -> None:
        """Forget every robot, edge and estimate; restart the random stream."""
        self._rng = np.random.default_rng([self.config.seed, 0x10CA])
        self._ids: list[int] = []
        self._index: dict[int, int] = {}
        self._uav: set[int] = set()
        self._pos = np.empty((0, 2))
        self._pos_buf = np.empty((0, 2))  # add_robot's storage: _pos is a view of it
        self._edges = EdgeStore()
        self._s1 = S1Cache()  # S1 edges found again only when the topology changed
        self._rows: list[tuple[int, int, int, float, float]] = []
        self._segments: list[tuple[np.ndarray, np.ndarray]] = []
        self._n_pending = 0
        self.tick = 0
        self.iterations = 0
        self.divergences = 0
        self.residual_m = 0.0
        self._status: tuple[str, ...] = ()
        self._std_m: np.ndarray | None = None
        self._edge_weight: dict[tuple[int, int], float] | None = {}
        self._weighted: tuple[Problem, np.ndarray, np.ndarray] | None = None
        self._measured_weight: np.ndarray | None = None
        self._weigh: tuple[Problem, SolveResult, np.ndarray] | None = None  # not read yet
        self._status_key: tuple[object, ...] = ()
        self._staggered: StaggeredStatus | None = None
        self._memo: dict[str, Any] = {}  # what the method's solves keep between ticks

    # -- events -------------------------------------------------------------------------
    def add_robot(self, robot_id: int, is_uav: bool = False) -> None:
        """Make a robot known (idempotent); a UAV's long ranges act as emitter edges."""
        if robot_id not in self._index:
            self._index[robot_id] = len(self._ids)
            self._ids.append(robot_id)
            start = self._rng.uniform(0.0, self.config.init_span_m, size=(1, 2))
            n = self._pos.shape[0]
            buf = self._pos_buf  # room to grow: 10,000 robots joining cost O(n), not O(n^2)
            if self._pos.base is not buf or n >= buf.shape[0]:
                buf = np.empty((max(64, 2 * n), 2))
                buf[:n] = self._pos
                self._pos_buf = buf
            buf[n] = start[0]
            self._pos = buf[: n + 1]
        if is_uav:
            self._uav.add(robot_id)
        else:
            self._uav.discard(robot_id)

    def remove_robot(self, robot_id: int) -> None:
        """Forget a robot, its edges and its estimate."""
        if robot_id not in self._index:
            raise UnknownRobotError(f"robot {robot_id} is not known")
        k = self._index.pop(robot_id)
        self._ids.pop(k)
        self._pos = np.delete(self._pos, k, axis=0)
        self._index = {rid: i for i, rid in enumerate(self._ids)}
        self._uav.discard(robot_id)
        self._flush().drop_robot(robot_id)
        self._memo = {}

    def add_range(self, report: RangeReport) -> None:
        """Keep `report` as the latest measurement of its edge (both robots become known).
        Raises ConfigError if the report is unusable."""
        _check(report)
        self._keep(report)

    def _keep(self, report: RangeReport) -> None:
        a, b = report.source_id, report.target_id
        for rid in (a, b):
            if rid not in self._index:
                self.add_robot(rid)
        self._rows.append((report.t_ns, a, b, report.range_m, report.std_m))
        self._n_pending += 1
        if self._n_pending >= MAX_PENDING_REPORTS:  # no read for long: bounded memory
            self._flush()

    def add_ranges(self, reports: Sequence[RangeReport], checked: bool = False) -> None:
        """What `add_range` on each report in turn does (unknown robots become known in
        order), a large batch checked in a few array passes. Raises ConfigError, before
        changing anything, if a report is unusable. checked: the caller already refused
        (and counted) every report `RangeReport.problem` refuses, as the session does: only
        the ids are checked again."""
        n = len(reports)
        if n < BATCH_ARRAYS_FROM:  # numpy's per-call cost passes a loop's below this
            check = _check_ids if checked else _check
            for r in reports:
                check(r)
            for r in reports:
                self._keep(r)
            return
        cols = np.array([(r.t_ns, r.source_id, r.target_id) for r in reports], dtype=np.int64)
        vals = np.array([(r.range_m, r.std_m) for r in reports], dtype=float)
        self._add_arrays(cols, vals, lambda k: reports[k], checked)

    def add_range_columns(self, ranges: RangeColumns, checked: bool = False) -> None:
        """What `add_ranges` of `ranges.reports()` does, without the objects."""
        if len(ranges) == 0:
            return
        n = len(ranges)
        cols = np.empty((n, 3), dtype=np.int64)
        cols[:, 0], cols[:, 1], cols[:, 2] = ranges.t_ns, ranges.source_id, ranges.target_id
        vals = np.empty((n, 2))
        vals[:, 0], vals[:, 1] = ranges.range_m, ranges.std_m
        self._add_arrays(cols, vals, lambda k: ranges.reports()[k], checked)

    def _add_arrays(
        self,
        cols: np.ndarray,
        vals: np.ndarray,
        report: Callable[[int], RangeReport],
        checked: bool,
    ) -> None:
        """cols: (k, 3) int64 (t_ns, source, target); vals: (k, 2) (range_m, std_m)."""
        n = cols.shape[0]
        if not checked:
            z, std = vals[:, 0], vals[:, 1]
            bad = (
                (cols[:, 1] == cols[:, 2])
                | ~np.isfinite(z)
                | (z < 0)
                | (z > MAX_RANGE_M)
                | ~(np.isfinite(std) & (std >= 0))
            )
            if bad.any():
                r = report(int(np.argmax(bad)))
                raise ConfigError(f"unusable range report ({r.problem()}): {r}")
        if cols[:, 1:].min() < 0 or cols[:, 1:].max() > MAX_ID:
            raise ConfigError(f"robot ids must be in 0..{MAX_ID}")
        index = self._index
        ids = cols[:, 1:].ravel().tolist()
        if self.unknown(ids):
            for rid in ids:
                if rid not in index:
                    self.add_robot(rid)
        self._seal_rows()
        self._segments.append((cols, vals))
        self._n_pending += n
        if self._n_pending >= MAX_PENDING_REPORTS:
            self._flush()

    def _seal_rows(self) -> None:
        if self._rows:
            rows = self._rows
            cols = np.array([r[:3] for r in rows], dtype=np.int64)
            vals = np.array([r[3:] for r in rows], dtype=float)
            self._segments.append((cols, vals))
            self._rows = []

    def _flush(self) -> EdgeStore:
        """The edge store with every report added so far (they wait until a read needs
        them, so a report costs a list append and a tick's reports one array update)."""
        self._seal_rows()
        if self._segments:
            seg = self._segments
            cols = seg[0][0] if len(seg) == 1 else np.concatenate([c for c, _ in seg])
            vals = seg[0][1] if len(seg) == 1 else np.concatenate([v for _, v in seg])
            self._segments = []
            self._edges.update(cols[:, 1], cols[:, 2], vals[:, 0], vals[:, 1], cols[:, 0])
        self._n_pending = 0
        return self._edges

    def reconfigure(self, config: EngineConfig) -> None:
        """Change method or gains, keeping robots, edges and estimates (a warm restart)."""
        self.config = config
        self._memo = {}
        _warm_up(config.method)

    # -- queries ------------------------------------------------------------------------
    def knows(self, robot_id: int) -> bool:
        return robot_id in self._index

    def unknown(self, robot_ids: Iterable[int]) -> set[int]:
        """The ids among robot_ids that are not known (one set operation)."""
        return set(robot_ids).difference(self._index)

    @property
    def robot_ids(self) -> tuple[int, ...]:
        return tuple(self._ids)

    @property
    def uav_ids(self) -> tuple[int, ...]:
        return tuple(r for r in self._ids if r in self._uav)

    def edges(self, now_ns: int) -> list[EdgeView]:
        return list(self.edge_table(now_ns).views)

    def edge_table(self, now_ns: int) -> EdgeTable:
        """The edges now, as arrays (no object per edge until `views` is read)."""
        return EdgeTable.of(self._flush(), now_ns)

    def estimate(self, now_ns: int) -> Estimate:
        """The current estimates, without iterating."""
        edges = self._flush()
        newest = int(edges.t_ns.max()) if len(edges) else -1
        return Estimate(
            t_ns=now_ns,
            tick=self.tick,
            method=self.config.method,
            robot_ids=tuple(self._ids),
            position_m=self._pos.copy(),
            iterations=self.iterations,
            residual_m=self.residual_m,
            n_edges=len(edges),
            newest_report_ns=newest,
            uav_ids=self.uav_ids,
            status=self._status if len(self._status) == len(self._ids) else (),
            std_m=self._std_m
            if self._std_m is not None and self._std_m.size == len(self._ids)
            else None,
        )

    # -- the tick -----------------------------------------------------------------------
    def expire(self, now_ns: int) -> int:
        """Drop edges older than the TTL; returns how many were dropped."""
        cutoff = now_ns - int(self.config.edge_ttl_s * 1e9)
        return self._flush().drop_older(cutoff)

    def graph(self) -> RangeGraph:
        """The held edges as a RangeGraph over the engine's node order (edges by robot ids)."""
        e = self._flush()
        a, b = e.a, e.b
        ids = np.array(self._ids, dtype=np.int64)
        by_id = np.argsort(ids, kind="stable")
        ia = by_id[np.searchsorted(ids[by_id], a)]
        ib = by_id[np.searchsorted(ids[by_id], b)]
        uav = np.array(sorted(self._uav), dtype=np.int64)
        via = (np.isin(a, uav) | np.isin(b, uav)) & (e.range_m > self.config.radius_m)
        return RangeGraph(
            len(self._ids),
            np.minimum(ia, ib).astype(np.int64),
            np.maximum(ia, ib).astype(np.int64),
            e.range_m.copy(),
            via,
        )

    def _assess_status(self, problem: Problem) -> None:
        """Each robot's localizability status and std, recomputed only when the graph (edge
        set, robots, UAVs) changed or every STATUS_EVERY ticks (single-robot flip tests);
        from STATUS_LAZY_FROM robots a slice of them each tick (`staggered_status`: a live
        swarm's edge set changes every tick, and the whole test costs about as much as the
        solve). Positions never depend on it."""
        ids = tuple(self._ids)
        key = (self._edges.keys.tobytes(), ids, tuple(sorted(self._uav)), self.config.method)
        if len(ids) >= STATUS_LAZY_FROM:
            self._staggered = advance_status(
                self._staggered,
                self.tick % STATUS_EVERY,
                STATUS_EVERY - 1,
                problem,
                self._pos,
                ids,
                *self._status_inputs(),
                topology=key,
            )
            self._status = self._staggered.statuses(ids)
            self._std_m = None
            return
        if self.tick % STATUS_EVERY and key == self._status_key:
            return
        uav, sigma = self._status_inputs()
        # the tick's cheap tests only: no pair or group flips, no refined flips (tens of ms)
        loc = assess_problem(problem, self._pos, uav=uav, sigma_m=sigma, refine=False, groups=False)
        self._status = loc.status
        self._status_key = key
        self._std_m = None
        if len(self._ids) <= MAX_STD_ROBOTS:
            self._read_weights()
            scale = sigma or loc.sigma_m
            self._std_m = robot_std(
                problem,
                self._pos,
                loc.rigid,
                sigma,
                self._measured_weight,
                candidates=np.array([s == LOCALIZED for s in loc.status]),
                tolerance_m=TOLERANCE_SIGMAS * scale,
            )
            self._status = mark_uncertain(loc, self._std_m, scale).status

    def _status_inputs(self) -> tuple[int | None, float | None]:
        """The UAV's index (the main component's) and the range sigma (the median stated
        std; None when no report states one)."""
        uav = next((self._index[u] for u in sorted(self._uav)), None)
        stds = self._edges.std_m[self._edges.std_m > 0]
        return uav, float(np.median(stds)) if stds.size else None

    def _keep_edge_weights(self, problem: Problem, res: SolveResult) -> None:
        """Keep the robust loss's weight of each measured edge: computed when first read
        (`_read_weights`; a chunk's weights the next chunk replaces are never computed by
        a solver that defers them), mapped by robot ids when asked for (`edge_weights`)."""
        self._edge_weight = None
        self._weigh = (problem, res, np.array(self._ids))

    def _read_weights(self) -> None:
        """Compute the kept solve's weights, if not done yet (`_keep_edge_weights`)."""
        if self._weigh is None:
            return
        problem, res, ids = self._weigh
        self._weigh = None
        weight = res.weights()
        self._measured_weight = None if weight is None else weight[~problem.gated]
        self._weighted = None if weight is None else (problem, weight, ids)

    def edge_weights(self) -> dict[tuple[int, int], float]:
        """The last solve's robust weight in (0, 1] of each measured edge (ids a < b); an
        edge below OUTLIER_WEIGHT is an outlier. Empty for a plain-loss method."""
        if self._edge_weight is None:
            self._read_weights()
            self._edge_weight = {}
            if self._weighted is not None:
                problem, weight, ids = self._weighted
                keep = np.flatnonzero(~problem.gated)
                a, b = ids[problem.edge_i[keep]], ids[problem.edge_j[keep]]
                lo, hi = np.minimum(a, b).tolist(), np.maximum(a, b).tolist()
                self._edge_weight = dict(
                    zip(zip(lo, hi, strict=True), weight[keep].tolist(), strict=True)
                )
        return dict(self._edge_weight)

    def step(self, k: int, now_ns: int) -> Estimate:
        """Expire stale edges, run k iterations warm-started, and return the estimate."""
        return self.run_tick(k, now_ns)[0]

    def run_tick(
        self, k: int, now_ns: int, chunk: int | None = None, budget_s: float | None = None
    ) -> tuple[Estimate, int]:
        """Expire stale edges, run up to k iterations warm-started; (estimate, iterations run).

        chunk: run the iterations in solves of `chunk` (None: one solve of k, as recordings
        made before chunks replay). budget_s: stop between chunks once this much wall time
        has passed (at least one chunk always runs). The count returned includes a chunk
        that diverged, so replaying that count reproduces the tick exactly.
        """
        self.expire(now_ns)
        cfg = self.config
        method = get_method(cfg.method)
        done = 0
        if len(self._edges) and k > 0:
            size = k if chunk is None else max(1, min(chunk, k))
            solver = replace(cfg.solver, iterations=size)
            graph = self.graph()
            s1 = self._s1.edges(graph) if method.uses_s1 else None
            problem = build_problem(graph, method, solver, cfg.radius_m, s1)
            t0 = time.perf_counter()
            while done < k:
                n = min(size, k - done)
                done += n
                cfg_n = replace(solver, iterations=n)
                try:
                    if method.memo:
                        res = method.solve_memo(problem, self._pos, cfg_n, n, self._memo)
                    else:
                        res = method.solve(problem, self._pos, cfg_n, n)
                except DivergenceError as exc:
                    self.divergences += 1
                    self._memo = {}
                    log.warning("engine diverged (%s); restarting from random estimates", exc)
                    self._pos = self._rng.uniform(0.0, cfg.init_span_m, size=(len(self._ids), 2))
                    break
                self._pos = res.estimate_m
                self.residual_m = res.residual_m
                self.iterations += n
                self._keep_edge_weights(problem, res)
                if budget_s is not None and time.perf_counter() - t0 >= budget_s:
                    break
            self._assess_status(problem)
        self.tick += 1
        return self.estimate(now_ns), done
