"""Emulated swarms beyond 249 vehicles, through gateways: node ids end to end."""

import numpy as np
import pytest

from bridges.emulator import EmulatorConfig, Swarm, make_swarm
from bridges.gateways import GatewaySwarm, neighbour_pairs
from bridges.ingest import Ingest
from dcl_gcs.engine import EngineConfig, Localizer
from dcl_gcs.errors import ConfigError
from dcl_gcs.events import RangeReport, TruthSample, VehicleSeen

BIG = EmulatorConfig(
    formation="random", robots=10_000, side_m=100.0, radius_m=1.5, rate_hz=1.0, gateways=4
)


def _events(swarm, duration_s: float, ing: Ingest | None = None):
    ing = ing or Ingest()
    return [e for d in swarm.datagrams(duration_s) for e in ing.feed(d.data, d.t_ns, "u").events]


def test_ten_thousand_robots_through_four_gateways_arrive_by_node_id():
    sw = make_swarm(BIG)
    assert isinstance(sw, GatewaySwarm)
    ing = Ingest()
    ev = _events(sw, 1.0, ing)
    ranges = [e for e in ev if isinstance(e, RangeReport)]
    nodes = {e.source_id for e in ranges} | {e.target_id for e in ranges}
    truth = {e.robot_id for e in ev if isinstance(e, TruthSample)}
    assert truth == set(sw.system_ids.tolist()) and len(truth) == 10_000
    assert nodes <= truth and len(nodes) > 9_900  # a few random robots have no neighbour
    assert len(ranges) == sw.stats.ranges
    assert max(nodes) == 1000 + 9_999
    st = ing.stats(0)
    assert st.rejected == {} and st.lost == 0
    # the UAV is a vehicle of its own; the gateways are heard but are not robots
    assert [(v.system_id, v.is_uav) for v in st.vehicles] == [(1, True)]
    assert {e.robot_id for e in ev if isinstance(e, VehicleSeen)} == {1}


def test_ranges_match_the_truth_and_every_neighbour_pair_comes_both_ways():
    cfg = EmulatorConfig(formation="random", robots=400, side_m=10.0, radius_m=1.0, gateways=3)
    sw = GatewaySwarm(cfg)
    ev = _events(sw, 0.1)
    pos = {e.robot_id: (e.x_m, e.y_m) for e in ev if isinstance(e, TruthSample)}
    pairs = set()
    for e in ev:
        if isinstance(e, RangeReport):
            d = np.hypot(*np.subtract(pos[e.source_id], pos[e.target_id]))
            assert e.range_m == pytest.approx(d, abs=1e-5)
            pairs.add((e.source_id, e.target_id))
    assert all((b, a) in pairs for a, b in pairs if a != 1)  # the UAV (1) ranges to all
    assert {b for a, b in pairs if a == 1} == set(pos) - {1}


def test_neighbour_pairs_agree_with_all_pairs():
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 5, size=(300, 2))
    src, dst = neighbour_pairs(pos, 0.7)
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    np.fill_diagonal(d, np.inf)
    want = np.argwhere(d <= 0.7)
    assert np.array_equal(np.column_stack([src, dst]), want)


def test_same_seed_same_bytes():
    cfg = EmulatorConfig(robots=64, gateways=2, loss_pct=5, jitter_ms=20, seed=4)
    a = [(d.t_ns, d.data) for d in make_swarm(cfg).datagrams(0.5)]
    assert a == [(d.t_ns, d.data) for d in make_swarm(cfg).datagrams(0.5)]
    assert [t for t, _ in a] == sorted(t for t, _ in a)


def test_gateways_give_the_engine_the_same_graph_as_vehicles():
    """The same 25-robot lattice, by vehicle and through gateways: the same edges (by
    truth position) and the same UAV."""

    def edges(cfg: EmulatorConfig) -> list[tuple[float, ...]]:
        ing = Ingest()
        loc = Localizer(EngineConfig(radius_m=cfg.radius_m, seed=0))
        truth: dict[int, tuple[float, float]] = {}
        for e in _events(make_swarm(cfg), 0.3, ing):
            if isinstance(e, VehicleSeen):
                loc.add_robot(e.robot_id, e.is_uav)
            elif isinstance(e, RangeReport):
                loc.add_range(e)
            elif isinstance(e, TruthSample):
                truth[e.robot_id] = (e.x_m, e.y_m)
        assert len(loc.uav_ids) == 1 and len(loc.robot_ids) == 25
        uav = truth[loc.uav_ids[0]]
        rows: list[tuple[float, ...]] = []  # (UAV x, y, one end x, y, other end x, y, range)
        for v in loc.edges(0):
            a_m, b_m = sorted((truth[v.a], truth[v.b]))
            rows.append((*uav, *a_m, *b_m, round(v.range_m, 6)))
        return sorted(rows)

    assert edges(EmulatorConfig(robots=25)) == edges(EmulatorConfig(robots=25, gateways=2))


def test_per_vehicle_ranges_and_a_gateway_feed_one_ingest():
    ing = Ingest()
    ev = _events(Swarm(EmulatorConfig(robots=9, seed=1)), 0.1, ing)
    gw = make_swarm(EmulatorConfig(robots=9, gateways=1, first_system_id=100))
    ev += _events(gw, 0.1, ing)
    ids = {i for e in ev if isinstance(e, RangeReport) for i in (e.source_id, e.target_id)}
    assert ids == set(range(1, 10)) | set(gw.system_ids.tolist())
    assert 100 in ids and 101 not in ids  # the gateway's UAV is a robot, the gateway not
    assert ing.stats(0).rejected == {}


def test_ids_that_collide_or_overflow_are_a_clear_error():
    with pytest.raises(ConfigError, match="gateways"):
        EmulatorConfig(gateways=-1)
    with pytest.raises(ConfigError, match="last vehicle id"):
        GatewaySwarm(EmulatorConfig(gateways=249))
    with pytest.raises(ConfigError, match="node ids"):
        GatewaySwarm(EmulatorConfig(gateways=2, first_node_id=2))
