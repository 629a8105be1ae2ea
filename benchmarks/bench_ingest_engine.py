"""Ranges per second from datagrams to the engine's edge store, against bare Ingest.feed.

The same emulated datagrams (decoded once up front, so the emulator's cost is not timed) go
through, in the same run, best of --repeat:
1. reference: bare `Ingest.feed` per datagram;
2. `Session.on_data` (Ingest.feed, the session's checks, `Localizer.add_ranges`), plus one
   `Localizer.expire` per emulated tick, which lands the tick's reports in the edge store;
3. the same with a Recorder (MCAP, raw frames and decoded ranges), timed through close().
Swarms: 10,000 robots through 4 gateways at 1 Hz (the issue's 50k ranges/s case) and 249
robots each its own MAVLink vehicle at 10 Hz. Solving is not timed (see bench_kernel.py).

Run: .venv/bin/python benchmarks/bench_ingest_engine.py [--seconds 3] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")


def swarms(seconds: float) -> dict[str, tuple[Any, float]]:
    from bridges.emulator import EmulatorConfig

    return {
        "10000 robots, 4 gateways, 1 Hz": (
            EmulatorConfig(
                formation="random",
                robots=10_000,
                side_m=100.0,
                radius_m=1.5,
                rate_hz=1.0,
                gateways=4,
                noise_std_m=0.01,
            ),
            max(seconds, 1.0),
        ),
        "249 vehicles, 10 Hz": (
            EmulatorConfig(
                formation="random",
                robots=249,
                side_m=10.0,
                radius_m=1.5,
                rate_hz=10.0,
                noise_std_m=0.01,
            ),
            seconds,
        ),
    }


def bench_swarm(cfg: Any, seconds: float, repeat: int, directory: Path) -> dict[str, float]:
    from bridges.emulator import make_swarm
    from bridges.ingest import Ingest
    from dcl_gcs.app.session import Session
    from dcl_gcs.engine import EngineConfig, Localizer
    from logs.recorder import Recorder

    dgs = [(d.t_ns, d.data) for d in make_swarm(cfg).datagrams(seconds)]
    tick_ns = int(1e9 / cfg.rate_hz)
    ing = Ingest()
    ranges = sum(len(ing.feed(data, t, "udp").events) for t, data in dgs)  # events, ~ ranges
    engine_cfg = EngineConfig(radius_m=cfg.radius_m, edge_ttl_s=5.0)
    path = directory / "bench.mcap"

    def feed() -> float:
        ingest = Ingest()
        t0 = time.perf_counter()
        for t_ns, data in dgs:
            ingest.feed(data, t_ns, "udp")
        return time.perf_counter() - t0

    def session(record: bool) -> tuple[float, int]:
        rec = Recorder(path, {"config": {"method": "dcl-sparse"}}) if record else None
        s = Session(Localizer(engine_cfg), Ingest(), rec)
        next_tick = tick_ns
        t0 = time.perf_counter()
        for t_ns, data in dgs:
            if t_ns >= next_tick:
                s.engine.expire(next_tick)
                next_tick += tick_ns
            s.on_data(data, t_ns, "udp")
        s.engine.expire(next_tick)  # the last tick's reports land too
        if rec is not None:
            rec.close()
        dt = time.perf_counter() - t0
        return dt, len(s.engine.edges(next_tick))  # not timed: a list of every edge

    best = {"feed": float("inf"), "session": float("inf"), "recorded": float("inf")}
    n_edges = 0
    for _ in range(repeat):
        best["feed"] = min(best["feed"], feed())
        dt, n_edges = session(False)
        best["session"] = min(best["session"], dt)
        best["recorded"] = min(best["recorded"], session(True)[0])
    return {
        "datagrams": len(dgs),
        "ranges": ranges,
        "edges": n_edges,
        "feed_ranges_per_s": ranges / best["feed"],
        "session_ranges_per_s": ranges / best["session"],
        "recorded_ranges_per_s": ranges / best["recorded"],
        "session_over_feed": best["session"] / best["feed"],
        "recorded_over_feed": best["recorded"] / best["feed"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="emulated seconds of traffic")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as d:
        for name, (cfg, seconds) in swarms(args.seconds).items():
            r = out[name] = bench_swarm(cfg, seconds, args.repeat, Path(d))
            print(
                f"{name:32s} {r['ranges']:>9,} ranges: feed {r['feed_ranges_per_s']:>9,.0f}/s, "
                f"to the engine {r['session_ranges_per_s']:>9,.0f}/s "
                f"(x{r['session_over_feed']:.2f} of feed), recorded "
                f"{r['recorded_ranges_per_s']:>9,.0f}/s (x{r['recorded_over_feed']:.2f})"
            )
    res = Path(__file__).parent / "results"
    res.mkdir(exist_ok=True)
    (res / "bench_ingest_engine.json").write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
