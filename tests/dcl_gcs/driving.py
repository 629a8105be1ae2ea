"""Driving the incremental engine as the service does: every tick both ends report every
measured edge (ids 1-based, like MAVLink system ids), the UAV announced as one."""

from dcl_gcs.engine import Localizer
from dcl_gcs.events import Estimate, RangeReport
from dcl_gcs.scenario import Scenario
from dcl_gcs.trials import measured_graph

SEC = 1_000_000_000


def reports_for(sc: Scenario, t_ns: int, std_m: float = 0.01) -> list[RangeReport]:
    g = measured_graph(sc)
    out = []
    for i, j, z in zip(g.edge_i, g.edge_j, g.range_m, strict=True):
        out.append(RangeReport(t_ns, int(i) + 1, int(j) + 1, float(z), std_m, "test"))
        out.append(RangeReport(t_ns, int(j) + 1, int(i) + 1, float(z), std_m, "test"))
    return out


def drive(engine: Localizer, sc: Scenario, ticks: int, k: int = 20) -> Estimate:
    """`ticks` ticks of k iterations, 0.1 s apart; returns the last estimate."""
    if sc.emitter is not None:
        engine.add_robot(sc.emitter + 1, is_uav=True)
    est = engine.estimate(0)
    for t in range(ticks):
        now = t * SEC // 10
        for r in reports_for(sc, now):
            engine.add_range(r)
        est = engine.step(k, now)
    return est
