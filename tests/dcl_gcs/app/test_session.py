"""Session: who becomes a robot of the engine, and what a recording's start says."""

from __future__ import annotations

import pytest

from dcl_gcs.app.session import Session
from dcl_gcs.engine import Localizer
from dcl_gcs.events import Control, Estimate, RangeReport, VehicleSeen
from dcl_gcs.scoring import Scored


def test_a_heartbeat_alone_makes_no_robot_until_the_vehicle_ranges() -> None:
    s = Session(Localizer())
    s.on_event(VehicleSeen(1, 7, is_uav=True))
    s.on_event(VehicleSeen(2, 8, is_uav=False))
    assert s.engine.robot_ids == ()  # seen, but nothing to localize them with
    s.on_event(RangeReport(3, 7, 9, 0.3))
    assert set(s.engine.robot_ids) == {7, 9} and s.engine.uav_ids == (7,)
    assert s.control_config()["robots_on_range"] is True


def test_a_recording_from_before_keeps_its_heartbeat_robots() -> None:
    s = Session(Localizer())
    legacy = {k: v for k, v in s.control_config().items() if k != "robots_on_range"}
    s.control(Control(0, "start", legacy))
    s.on_event(VehicleSeen(1, 7, is_uav=False))
    assert s.engine.robot_ids == (7,)  # as that session ran, so it replays bit for bit


def test_gateway_columns_land_as_their_reports_would() -> None:
    """on_data's columns path against the same events one report at a time."""
    from bridges.emulator import EmulatorConfig, make_swarm
    from bridges.ingest import Ingest

    cfg = EmulatorConfig(
        formation="random", robots=400, side_m=12.0, radius_m=1.5, gateways=3, uavs=1
    )
    dgs = list(make_swarm(cfg).datagrams(2.0))
    fast = Session(Localizer(), Ingest())
    slow = Session(Localizer(), None)
    ing = Ingest()
    for dg in dgs:
        fast.on_data(dg.data, dg.t_ns, "udp")
        for ev in ing.feed(dg.data, dg.t_ns, "udp").events:
            slow.on_event(ev)
    now = dgs[-1].t_ns
    fast.land()  # columns wait for a tick (or anything that reads the engine) to land
    assert fast.engine.robot_ids == slow.engine.robot_ids
    assert fast.engine.edges(now) == slow.engine.edges(now)
    assert fast.counters.ranges == slow.counters.ranges > 1000
    assert (fast.engine.estimate(now).position_m == slow.engine.estimate(now).position_m).all()


@pytest.mark.parametrize("gateways", [0, 2], ids=["vehicles", "gateways"])
def test_listeners_hear_every_range_that_came_through_the_ingest(gateways: int) -> None:
    """The live Foxglove scene draws its graph from the session's listeners: the batch path
    (per-vehicle reports and gateway columns) must tell them, as on_event does."""
    from bridges.emulator import EmulatorConfig, make_swarm
    from bridges.ingest import Ingest

    cfg = EmulatorConfig(robots=36 if gateways else 9, radius_m=1.5, gateways=gateways)
    s = Session(Localizer(), Ingest())
    heard: list[RangeReport] = []
    s.listeners.append(lambda ev: heard.append(ev) if isinstance(ev, RangeReport) else None)
    for dg in make_swarm(cfg).datagrams(1.0):
        s.on_data(dg.data, dg.t_ns, "udp")
    assert len(heard) == s.counters.ranges > 50


@pytest.mark.slow
def test_columns_landed_at_each_tick_give_the_estimates_of_landing_each_datagram() -> None:
    """A tick's worth of gateway datagrams goes to the engine as one batch: the same robots,
    edges and estimates, bit for bit, as landing every datagram on arrival."""
    from bridges.emulator import EmulatorConfig, make_swarm
    from bridges.ingest import Ingest

    cfg = EmulatorConfig(
        formation="random", robots=120, side_m=6.0, radius_m=1.5, gateways=2, uavs=1
    )
    dgs = list(make_swarm(cfg).datagrams(1.5))
    batched, each = Session(Localizer(), Ingest()), Session(Localizer(), Ingest())
    next_tick = dgs[0].t_ns + 100_000_000
    for dg in dgs:
        while dg.t_ns >= next_tick:
            a, b = batched.tick(next_tick), each.tick(next_tick)
            assert a.robot_ids == b.robot_ids and (a.position_m == b.position_m).all()
            next_tick += 100_000_000
        batched.on_data(dg.data, dg.t_ns, "udp")
        each.on_data(dg.data, dg.t_ns, "udp")
        each.land()
    assert batched.counters.ticks == each.counters.ticks > 10
    assert batched.counters.ranges == each.counters.ranges > 500


@pytest.mark.parametrize("record", [False, True], ids=["bare", "recorded"])
def test_runs_of_datagrams_fed_together_give_what_feeding_each_gives(tmp_path, record) -> None:
    """drive(batch_frames=True) hands each run of raw frames to on_datagrams (array passes):
    the same estimates bit for bit, the same counters and link stats, the same recording."""
    from bridges.emulator import EmulatorConfig, Swarm
    from bridges.ingest import Ingest
    from dcl_gcs.app.driver import drive
    from dcl_gcs.app.sources import T0_NS, synthetic_events
    from dcl_gcs.engine import EngineConfig
    from logs.reader import open_session
    from logs.recorder import Recorder

    cfg = EmulatorConfig(
        formation="random", robots=40, radius_m=0.3, noise_std_m=0.01, loss_pct=3, uavs=1, seed=2
    )
    runs = []
    for batched in (False, True):
        path = tmp_path / f"{batched}.mcap"
        rec = Recorder(path, {}) if record else None
        s = Session(Localizer(EngineConfig(radius_m=0.3)), Ingest(), rec, views=False)
        ests: list[Estimate] = []

        def keep(est: Estimate, _score: Scored | None, ests: list[Estimate] = ests) -> None:
            ests.append(est)

        s.subscribers.append(keep)
        events = synthetic_events(Swarm(cfg, signing_t0_unix_ns=T0_NS), 3.0)
        drive(s, [s.start_control(T0_NS), *events], batch_frames=batched)
        if rec is not None:
            rec.close()
        topics = (
            [(m.topic, m.log_time_ns, m.payload) for m in open_session(path).messages()]
            if record
            else []
        )
        runs.append((s, ests, topics))
    (a, ea, ta), (b, eb, tb) = runs
    assert len(ea) == len(eb) == 31
    for x, y in zip(ea, eb, strict=True):
        assert x.robot_ids == y.robot_ids and (x.position_m == y.position_m).all()
    assert a.counters == b.counters and a.counters.ranges > 1000
    report_a, report_b = a.report(T0_NS + 3 * 10**9), b.report(T0_NS + 3 * 10**9)
    assert report_a is not None and report_b is not None  # both have an ingest
    assert report_a.as_dict() == report_b.as_dict()
    assert ta == tb
