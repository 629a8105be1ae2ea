"""The autopilot downlink's cost at scale, as ratios measured in the same run:

1. framing (`SwarmFrame.update`, anchored, 200 robots) per tick, against the engine's own
   tick (`Localizer.step`, 20 iterations) on the same swarm;
2. packing one frame per vehicle (VISION_POSITION_ESTIMATE or ODOMETRY, `Downlink.fixes`)
   for 200 vehicles, against the engine's tick: what one send costs, and so what
   `--downlink-hz` costs per second (the engine ticks at 10 Hz).

    .venv/bin/python benchmarks/bench_downlink.py [--robots 200] [--repeat 5]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from functools import partial

from bridges.autopilot import Fix
from bridges.downlink import Downlink
from bridges.ingest import Route
from dcl_gcs.engine import EngineConfig, Localizer
from dcl_gcs.events import RangeReport
from dcl_gcs.frame import Anchor, FrameSpec, SwarmFrame
from dcl_gcs.scenario import ggr_threshold, make_scenario
from dcl_gcs.trials import measured_graph


def best(fn: Callable[[], object], repeat: int) -> float:
    out: list[float] = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


class FixedRoutes:
    """A `RouteSource` whose routes never expire: robot id -> route."""

    def __init__(self, routes: dict[int, Route]) -> None:
        self._routes = routes

    def route(self, system_id: int, now_ns: int) -> Route | None:
        return self._routes.get(system_id)


def send_all(dl: Downlink, fixes: dict[int, Fix], routes: dict[int, Route]) -> None:
    """Pack one frame for every vehicle's fix, stamped now."""
    dl.fixes(fixes, time.time_ns(), routes)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    n = args.robots
    radius = 1.5 * ggr_threshold(n)
    sc = make_scenario("random", n, radius_m=radius, noise_std_m=0.01, emitter=None, seed=1)
    engine = Localizer(EngineConfig(method="dcl-sparse", radius_m=radius, seed=1))
    g = measured_graph(sc)
    for i, j, z in zip(g.edge_i, g.edge_j, g.range_m, strict=True):
        engine.add_range(RangeReport(0, int(i) + 1, int(j) + 1, float(z), 0.01))
    est = engine.step(20, 0)
    t_tick = best(lambda: engine.step(20, 0), args.repeat)
    spec = FrameSpec(anchors=tuple(Anchor(r, *sc.truth_m[r - 1]) for r in (1, 2, 3)))
    frame = SwarmFrame(spec)
    t_frame = best(lambda: frame.update(est), args.repeat)
    framed = frame.update(est)
    if framed is None:
        raise SystemExit("fewer than two robots localized: nothing to frame")
    routes = {rid: Route("udpin:x", ("127.0.0.1", 20000 + rid), 0) for rid in framed.robot_ids}
    fixes: dict[int, Fix] = {}
    for k, rid in enumerate(framed.robot_ids):
        north_m, east_m, down_m = (float(v) for v in framed.ned_m[k])
        fixes[rid] = Fix(north_m, east_m, down_m, 0.05, 0)
    print(f"{n} robots, {est.n_edges} edges; engine tick (20 iterations): {t_tick * 1e3:.2f} ms")
    print(f"framing per tick: {t_frame * 1e3:.3f} ms = {t_frame / t_tick:.3f} x the tick")
    for message in ("vision", "odometry"):
        dl = Downlink(FixedRoutes(routes), message=message)
        t_send = best(partial(send_all, dl, fixes, routes), args.repeat)
        print(
            f"{message}: one frame to each of {n} vehicles {t_send * 1e3:.2f} ms = "
            f"{t_send / t_tick:.2f} x the tick; at 50 Hz {50 * t_send * 100:.0f}% of a core"
        )


if __name__ == "__main__":
    main()
