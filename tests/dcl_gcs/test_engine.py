import numpy as np
import pytest

from dcl_gcs.engine import EngineConfig, Localizer
from dcl_gcs.errors import ConfigError, UnknownRobotError
from dcl_gcs.events import RangeReport, horizontal_range
from dcl_gcs.metrics import ale
from dcl_gcs.scenario import make_scenario
from tests.dcl_gcs.driving import SEC, drive


def truth_in_engine_order(sc, est):
    return sc.truth_m[[rid - 1 for rid in est.robot_ids]]


def test_incremental_engine_converges_like_the_batch_method():
    sc = make_scenario(radius_m=0.67, seed=3)
    eng = Localizer(EngineConfig(method="dcl-sparse", radius_m=0.67))
    first = drive(eng, sc, ticks=1, k=0)
    start = ale(truth_in_engine_order(sc, first), first.position_m)
    est = drive(eng, sc, ticks=100)
    assert ale(truth_in_engine_order(sc, est), est.position_m) < 0.05 * start
    assert sc.emitter is not None and est.uav_ids == (sc.emitter + 1,)
    assert est.iterations == 100 * 20


def test_same_events_give_bit_identical_estimates():
    sc = make_scenario(radius_m=0.4, noise_std_m=0.02, seed=1)
    a = drive(Localizer(EngineConfig(radius_m=0.4, seed=7)), sc, ticks=20)
    b = drive(Localizer(EngineConfig(radius_m=0.4, seed=7)), sc, ticks=20)
    assert a.robot_ids == b.robot_ids and np.array_equal(a.position_m, b.position_m)


def test_stale_edges_expire_and_robots_come_and_go():
    eng = Localizer(EngineConfig(radius_m=1.0, edge_ttl_s=2.0))
    eng.add_range(RangeReport(0, 1, 2, 0.5))
    eng.add_range(RangeReport(1 * SEC, 2, 3, 0.5))
    assert [(e.a, e.b) for e in eng.edges(1 * SEC)] == [(1, 2), (2, 3)]
    eng.step(1, int(2.5 * SEC))
    assert [(e.a, e.b) for e in eng.edges(int(2.5 * SEC))] == [(2, 3)]
    eng.remove_robot(2)
    assert eng.robot_ids == (1, 3) and eng.edges(0) == []
    with pytest.raises(UnknownRobotError):
        eng.remove_robot(42)


def test_latest_report_wins_and_older_ones_are_ignored():
    eng = Localizer()
    eng.add_range(RangeReport(5, 1, 2, 0.5))
    eng.add_range(RangeReport(3, 2, 1, 0.9))
    assert eng.edges(5)[0].range_m == 0.5


@pytest.mark.parametrize(
    "bad",
    [RangeReport(0, 1, 1, 0.3), RangeReport(0, 1, 2, float("nan")), RangeReport(0, 1, 2, -1.0)],
)
def test_unusable_reports_are_refused(bad):
    eng = Localizer()
    with pytest.raises(ConfigError):
        eng.add_range(bad)
    assert eng.robot_ids == ()


def test_horizontal_range_removes_the_height_difference():
    h, s = horizontal_range(5.0, 3.0, 0.1)
    assert h == pytest.approx(4.0) and s == pytest.approx(0.1 * 5 / 4)
    assert horizontal_range(1.0, 2.0, 0.1) == (0.0, 0.1)
