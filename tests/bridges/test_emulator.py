"""The emulator: deterministic, its UAV at altitude localizes as well as in the plane."""

import numpy as np
import pytest

from bridges.emulator import EmulatorConfig, Swarm
from bridges.ingest import Ingest
from dcl_gcs.engine import EngineConfig, Localizer
from dcl_gcs.errors import ConfigError
from dcl_gcs.events import RangeReport, TruthSample, VehicleSeen
from dcl_gcs.metrics import aligned_rmse


def test_same_seed_same_bytes_and_times():
    cfg = EmulatorConfig(robots=16, loss_pct=5, jitter_ms=30, motion="walk", speed_m_s=0.1, seed=9)
    a = [(d.t_ns, d.data) for d in Swarm(cfg).datagrams(1.0)]
    b = [(d.t_ns, d.data) for d in Swarm(cfg).datagrams(1.0)]
    assert a == b
    assert [t for t, _ in a] == sorted(t for t, _ in a)
    c = [(d.t_ns, d.data) for d in Swarm(EmulatorConfig(robots=16, seed=10)).datagrams(1.0)]
    assert a != c


def test_uavs_are_marked_and_truth_comes_from_its_own_system():
    sw = Swarm(EmulatorConfig(robots=16, uavs=2, seed=1))
    ing = Ingest()
    ev = [e for d in sw.datagrams(0.2) for e in ing.feed(d.data, d.t_ns, "u").events]
    uavs = {e.robot_id for e in ev if isinstance(e, VehicleSeen) and e.is_uav}
    assert len(uavs) == 2
    assert {e.robot_id for e in ev if isinstance(e, TruthSample)} == set(sw.system_ids.tolist())
    assert ing.stats(0).as_dict()["truth_sources"][0]["system_id"] == 250


def test_bad_config_is_a_clear_error():
    with pytest.raises(ConfigError):
        EmulatorConfig(loss_pct=100)
    with pytest.raises(ConfigError):
        EmulatorConfig(rate_hz=0)
    with pytest.raises(ConfigError, match="vehicle id"):
        Swarm(EmulatorConfig(formation="random", robots=260))


def _localize(cfg: EmulatorConfig) -> float:
    """Aligned RMSE (m) of the engine fed by Ingest from the emulator's datagrams."""
    ing = Ingest()
    loc = Localizer(EngineConfig(radius_m=cfg.radius_m, seed=0))
    truth: dict[int, tuple[float, float]] = {}
    for d in Swarm(cfg).datagrams(0.3):
        for e in ing.feed(d.data, d.t_ns, "udp").events:
            if isinstance(e, VehicleSeen):
                loc.add_robot(e.robot_id, e.is_uav)
            elif isinstance(e, RangeReport):
                loc.add_range(e)
            elif isinstance(e, TruthSample):
                truth[e.robot_id] = (e.x_m, e.y_m)
    est = loc.step(3000, 300_000_000)
    assert len(est.uav_ids) == 1
    return aligned_rmse(np.array([truth[r] for r in est.robot_ids]), est.position_m)


def test_a_uav_at_2_m_with_known_altitude_localizes_as_well_as_one_in_the_plane():
    plane = _localize(EmulatorConfig(uav_altitude_m=0.0, seed=1))
    high = _localize(EmulatorConfig(uav_altitude_m=2.0, seed=1))
    blind = _localize(EmulatorConfig(uav_altitude_m=2.0, seed=1, report_altitude=False))
    assert plane < 1e-4
    assert high < 1e-4  # as good as in the plane
    assert blind > 0.05  # the same slant ranges taken as horizontal: badly wrong
