import numpy as np

from dcl_gcs.engine import EngineConfig, Localizer
from dcl_gcs.events import RangeReport


def test_the_engine_publishes_each_robots_status():
    truth = {
        1: (0.0, 0.0),
        2: (1.0, 0.0),
        3: (0.0, 1.0),
        4: (1.0, 1.0),
        8: (5.0, 5.0),
        9: (5.5, 5.0),
    }
    pairs = [(1, 2), (1, 3), (2, 4), (3, 4), (1, 4), (2, 3), (8, 9)]
    loc = Localizer(EngineConfig(method="central", radius_m=1.5, init_span_m=2.0))
    for a, b in pairs:
        d = float(np.hypot(*np.subtract(truth[a], truth[b])))
        loc.add_range(RangeReport(0, a, b, d, 0.01))
    est = loc.step(20, 1)
    status = dict(zip(est.robot_ids, est.status, strict=True))
    assert status == {
        1: "localized",
        2: "localized",
        3: "localized",
        4: "localized",
        8: "unlocalizable",
        9: "unlocalizable",
    }


def test_the_engine_publishes_std_and_edge_weights():
    rng = np.random.default_rng(2)
    truth = {k + 1: tuple(rng.uniform(0.0, 2.0, 2)) for k in range(12)}
    loc = Localizer(EngineConfig(method="central", radius_m=1.2, init_span_m=2.0))
    for a in truth:
        for b in truth:
            d = float(np.hypot(*np.subtract(truth[a], truth[b])))
            if a < b and d <= 1.2:
                loc.add_range(RangeReport(0, a, b, d + rng.normal(0.0, 0.01), 0.01))
    for t in range(5):
        est = loc.step(50, t + 1)
    assert est.std_m is not None and est.std_m.shape == (12,)
    done = [s == "localized" for s in est.status]
    assert np.all(np.isfinite(est.std_m[done])) and np.all(est.std_m[done] < 0.1)
    w = loc.edge_weights()
    assert set(w) == {(e.a, e.b) for e in loc.edges(0)} and all(0 < v <= 1 for v in w.values())
