"""The API's views shaped from the domain's values: one tick's estimate for REST, the
WebSocket stream and whoever else publishes a tick; the tick timing, the engine settings,
and what makes health "degraded". The composition root's backend (`dcl_gcs.app.backend`)
calls these; no service type is needed here.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Protocol, cast, get_args

import numpy as np

from api.views import (
    EdgeView,
    EngineSettings,
    EstimateView,
    GraphView,
    Kind,
    PlacedRobot,
    RecordingStatus,
    RobotEstimate,
    RobotStatus,
    RobotView,
    SolverSettings,
    TickMessage,
    TickTiming,
)
from dcl_gcs.robust import OUTLIER_WEIGHT

if TYPE_CHECKING:
    from dcl_gcs.engine import EdgeView as EngineEdge
    from dcl_gcs.engine import EngineConfig
    from dcl_gcs.events import Estimate
    from dcl_gcs.scoring import Scored


class TickerPart(Protocol):
    """The tick loop's figures (`dcl_gcs.app.engine_thread.EngineThread`)."""

    @property
    def late_ticks(self) -> int: ...
    @property
    def overrun_ticks(self) -> int: ...
    @property
    def skipped_ticks(self) -> int: ...
    def durations_s(self) -> list[float]: ...


def _kind(rid: int, uav: set[int]) -> Kind:
    return "UAV" if rid in uav else "UGV"


STATUSES: frozenset[str] = frozenset(get_args(RobotStatus))


def _finite(v: float) -> float | None:
    f = float(v)
    return f if math.isfinite(f) else None


def robot_extras(est: Estimate) -> tuple[Sequence[str], Sequence[float | None]]:
    """Per-robot status and position std (m; None where unbounded), in `est.robot_ids`
    order; empty where the engine did not assess them (std beyond its robot limit). The one
    place to read them."""
    # a robot the engine cannot place has an infinite std: JSON has no Infinity, so None
    std = () if est.std_m is None else [_finite(v) for v in np.asarray(est.std_m).ravel()]
    return est.status, std


def _robot_status(value: str | None) -> RobotStatus | None:
    return cast(RobotStatus, value) if value in STATUSES else None


def estimate_view(est: Estimate, score: Scored | None, up: Mapping[int, bool]) -> EstimateView:
    """One tick's estimate as the API shows it; `up`: link state by robot id (absent: up)."""
    uav = set(est.uav_ids)
    status, std = robot_extras(est)
    robots = tuple(
        RobotEstimate(
            id=r,
            x_m=float(est.position_m[k, 0]),
            y_m=float(est.position_m[k, 1]),
            kind=_kind(r, uav),
            up=bool(up.get(r, True)),
            status=_robot_status(status[k]) if k < len(status) else None,
            std_m=std[k] if k < len(std) else None,
        )
        for k, r in enumerate(est.robot_ids)
    )

    def placed(points: Mapping[int, tuple[float, float]]) -> tuple[PlacedRobot, ...]:
        return tuple(PlacedRobot(r, float(x), float(y)) for r, (x, y) in points.items())

    return EstimateView(
        t_ns=est.t_ns,
        tick=est.tick,
        method=est.method,
        robots=robots,
        iterations=est.iterations,
        residual_m=float(est.residual_m),
        aligned_to_truth=None if score is None else placed(score.aligned_m),
        truth=None if score is None else placed(score.truth_m),
        ale=None if score is None else score.ale,
        rmse_m=None if score is None else score.rmse_m,
    )


def tick_message(
    est: Estimate, score: Scored | None, up: Mapping[int, bool], edges: Iterable[EngineEdge]
) -> TickMessage:
    """The WebSocket message of one tick (`TickMessage.to_json()` is what the hub sends)."""
    ids = set(est.robot_ids)
    pairs = tuple((e.a, e.b) for e in edges if e.a in ids and e.b in ids)
    return TickMessage.of(estimate_view(est, score, up), pairs)


def graph_view(
    edges: Iterable[EngineEdge],
    weights: Mapping[tuple[int, int], float],
    radius_m: float,
    edges_t_ns: int,
    now_ns: int,
) -> GraphView:
    """The sensing graph at now_ns: the edges' ages (given at edges_t_ns) brought forward,
    each with its robust weight and whether that marks an outlier (None for a plain loss)."""
    since_s = max(now_ns - edges_t_ns, 0) / 1e9

    def weighed(a: int, b: int) -> tuple[float | None, bool | None]:
        w = weights.get((a, b))
        return (None, None) if w is None else (w, w < OUTLIER_WEIGHT)

    views = tuple(
        EdgeView(e.a, e.b, e.range_m, e.std_m, max(e.age_s + since_s, 0.0), *weighed(e.a, e.b))
        for e in edges
    )
    return GraphView(t_ns=now_ns, radius_m=radius_m, edges=views)


def tick_timing(ticker: TickerPart, tick_hz: float) -> TickTiming:
    """The ticks' timing figures against their budget (1 / tick_hz)."""
    d = ticker.durations_s()
    if d:
        p50, p99, top = (float(x) for x in np.quantile(np.asarray(d), [0.5, 0.99, 1.0]))
    return TickTiming(
        late_ticks=ticker.late_ticks,
        overrun_ticks=ticker.overrun_ticks,
        skipped_ticks=ticker.skipped_ticks,
        budget_s=1.0 / tick_hz,
        last_s=float(d[-1]) if d else None,
        p50_s=p50 if d else None,
        p99_s=p99 if d else None,
        max_s=top if d else None,
    )


def problems(
    rec: RecordingStatus, timing: TickTiming, divergences: int, robots: Sequence[RobotView]
) -> tuple[str, ...]:
    """What makes health "degraded", one line each."""
    out = []
    if not rec.ok:
        out.append(f"recording failed or stopped: {rec.error or 'unknown error'}")
    if rec.budget_bytes is not None and rec.dir_bytes >= rec.budget_bytes:
        out.append(
            f"recording directory at its disk budget ({rec.dir_bytes / 1e6:.1f} of "
            f"{rec.budget_bytes / 1e6:.1f} MB)"
        )
    if divergences:
        out.append(f"engine restarted {divergences} time(s) after divergence")
    if timing.p99_s is not None and timing.p99_s > timing.budget_s:
        out.append(
            f"ticks overrun: p99 {timing.p99_s * 1e3:.0f} ms over the "
            f"{timing.budget_s * 1e3:.0f} ms budget ({timing.overrun_ticks} cut short, "
            f"{timing.skipped_ticks} skipped)"
        )
    unsure = [r for r in robots if r.status is not None and r.status != "localized"]
    if unsure:
        kinds = Counter(r.status for r in unsure)
        why = ", ".join(f"{n} {status}" for status, n in sorted(kinds.items()))
        ids = ", ".join(str(r.id) for r in unsure[:10])
        out.append(f"{len(unsure)} robot(s) not localized ({why}): {ids}")
    return tuple(out)


def engine_settings(cfg: EngineConfig) -> EngineSettings:
    """The engine's settings as the API shows them."""
    s = cfg.solver
    return EngineSettings(
        method=cfg.method,
        solver=SolverSettings(alpha=s.alpha, beta=s.beta, iterations=s.iterations, order=s.order),
        radius_m=cfg.radius_m,
        edge_ttl_s=cfg.edge_ttl_s,
        init_span_m=cfg.init_span_m,
        seed=cfg.seed,
    )
