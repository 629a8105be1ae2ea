"""Shaping: the API's views from the domain's values (no service needed)."""

from __future__ import annotations

import numpy as np

from api.shaping import estimate_view, graph_view, problems, tick_timing
from api.views import RecordingStatus, RobotView, TickTiming
from dcl_gcs.events import Estimate


def test_an_unbounded_std_and_an_unknown_status_show_as_none() -> None:
    est = Estimate(
        5,
        2,
        "dcl-mds",
        (1, 2),
        np.array([[0.0, 1.0], [2.0, 3.0]]),
        20,
        0.01,
        1,
        uav_ids=(2,),
        status=("localized", "bogus"),
        std_m=np.array([0.1, np.inf]),
    )
    view = estimate_view(est, None, {2: False})
    a, b = view.robots
    assert (a.kind, a.up, a.status, a.std_m) == ("UGV", True, "localized", 0.1)
    assert (b.kind, b.up, b.status, b.std_m) == ("UAV", False, None, None)
    assert view.ale is None and view.truth is None


class _Ticker:
    late_ticks, overrun_ticks, skipped_ticks = 1, 2, 3

    def durations_s(self) -> list[float]:
        return [0.01, 0.02, 0.5]


def test_tick_timing_against_the_budget() -> None:
    t = tick_timing(_Ticker(), tick_hz=10.0)
    assert t.budget_s == 0.1 and t.last_s == 0.5 and t.max_s == 0.5
    assert (t.late_ticks, t.overrun_ticks, t.skipped_ticks) == (1, 2, 3)
    assert (
        tick_timing(type("Idle", (_Ticker,), {"durations_s": lambda self: []})(), 10.0).p99_s
        is None
    )


def test_robots_not_localized_degrade_health() -> None:
    robots = [
        RobotView(1, "UGV", True, 0.1, status="localized"),
        RobotView(2, "UGV", True, 0.1, status="ambiguous"),
        RobotView(3, "UGV", True, 0.1),
        RobotView(4, "UGV", True, 0.1, status="uncertain"),
        RobotView(5, "UGV", True, 0.1, status="ambiguous"),
    ]
    found = problems(RecordingStatus(active=False), TickTiming(budget_s=0.1), 0, robots)
    assert found == ("3 robot(s) not localized (2 ambiguous, 1 uncertain): 2, 4, 5",)


def test_the_graph_ages_its_edges_to_now_and_marks_outliers() -> None:
    from dcl_gcs.engine import EdgeView as EngineEdge
    from dcl_gcs.robust import OUTLIER_WEIGHT

    edges = [EngineEdge(1, 2, 0.4, 0.01, 0.5), EngineEdge(2, 3, 0.3, 0.01, 0.0)]
    weights = {(1, 2): 1.0, (2, 3): OUTLIER_WEIGHT / 2}
    g = graph_view(edges, weights, 0.6, edges_t_ns=10**9, now_ns=2 * 10**9)
    assert g.t_ns == 2 * 10**9 and g.radius_m == 0.6
    assert [(e.age_s, e.outlier) for e in g.edges] == [(1.5, False), (1.0, True)]
    assert graph_view(edges, {}, 0.6, 0, 0).edges[0].weight is None
