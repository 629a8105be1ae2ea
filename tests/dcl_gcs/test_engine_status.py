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
