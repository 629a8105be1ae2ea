"""The live engine with each method beyond the paper, fed as the service feeds it: both ends
report every measured edge each tick, the UAV announced as one, 20 iterations a tick."""

import numpy as np
import pytest

from dcl_gcs.engine import EngineConfig, Localizer
from dcl_gcs.metrics import ale
from dcl_gcs.scenario import make_scenario
from tests.dcl_gcs.driving import SEC, reports_for

TICKS = 50
K = 20


def scenario(seed=0):
    return make_scenario("lattice", 25, radius_m=0.4, noise_std_m=0.01, seed=seed)


def feed(engine, sc, now_ns):
    for r in reports_for(sc, now_ns):
        engine.add_range(r)


def run(method, sc, ticks=TICKS):
    """(ALE of the start, ALE after each tick (ticks,), the last Estimate)."""
    eng = Localizer(EngineConfig(method=method, radius_m=sc.radius_m, seed=sc.seed))
    eng.add_robot(sc.emitter + 1, is_uav=True)
    feed(eng, sc, 0)
    first = eng.step(0, 0)  # no iterations: the random start
    truth = sc.truth_m[[r - 1 for r in first.robot_ids]]
    start = ale(truth, first.position_m)
    curve = []
    est = first
    for t in range(1, ticks + 1):
        now = t * SEC // 10
        feed(eng, sc, now)
        est = eng.step(K, now)
        curve.append(ale(truth, est.position_m))
    return start, np.array(curve), est


@pytest.fixture(scope="module")
def sparse_curves():
    """dcl-sparse's ALE after each tick, per seed (seed 0: it stalls in a fold near 95)."""
    return {seed: run("dcl-sparse", scenario(seed))[1] for seed in (0, 1)}


@pytest.mark.parametrize("method", ["central", "dcl-mds"])
@pytest.mark.parametrize("seed", [0, 1])
def test_engine_converges_with_the_method(method, seed, sparse_curves):
    sc = scenario(seed)
    start, curve, est = run(method, sc)
    assert est.method == method and est.uav_ids == (sc.emitter + 1,)
    assert est.iterations == TICKS * K and len(est.robot_ids) == 25
    assert np.isfinite(est.position_m).all()
    sparse = sparse_curves[seed]
    assert curve[-1] < 0.05 * start  # well below the start (measured: 3 %)
    assert curve[-1] <= sparse[-1]  # and at or below dcl-sparse's after 50 ticks
    assert curve[9] < 0.25 * sparse[9]  # much faster: after 10 ticks
    assert np.abs(np.diff(curve[-10:])).max() < 0.01 * curve[-1]  # settled, no frame jumps


@pytest.mark.parametrize("method", ["central", "dcl-mds"])
def test_engine_replay_gives_identical_estimates(method):
    sc = scenario(0)
    a = run(method, sc, ticks=8)[2]
    b = run(method, sc, ticks=8)[2]
    assert a.robot_ids == b.robot_ids and np.array_equal(a.position_m, b.position_m)
