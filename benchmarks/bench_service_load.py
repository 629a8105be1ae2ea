"""Load: 200 robots through the real service. Does ingest keep up and the tick stay on time?

Datagrams sent by the emulator vs read by the service (equal, and no growing gap while
running), the tick interval against its period (p50/p99/max lateness), late ticks.

    .venv/bin/python benchmarks/bench_service_load.py [--robots 200] [--seconds 5]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _service_run import run_service

from bridges.emulator import EmulatorConfig


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--robots", type=int, default=200)
    p.add_argument("--seconds", type=float, default=5.0)
    p.add_argument("--radius", type=float, default=0.15, help="sensing radius, m (1 m square)")
    p.add_argument("--tick-hz", type=float, default=10.0)
    a = p.parse_args()
    emu = EmulatorConfig(
        formation="random", robots=a.robots, radius_m=a.radius, noise_std_m=0.01, seed=0
    )
    run = run_service(emu, a.seconds, tick_hz=a.tick_hz, radius_m=a.radius)
    assert run.emulator is not None and run.service is not None
    sent = run.emulator.datagrams
    read = run.service.session.counters.frames
    period_s = 1.0 / a.tick_hz
    late_ms = (np.diff(run.tick_wall_s) - period_s) * 1e3
    rates = np.diff([n for _, n in run.reads_at]) / np.diff([t for t, _ in run.reads_at])
    busy = rates[1 : max(2, int(len(rates) * a.seconds / (a.seconds + 0.3)) - 1)]
    tick_ms = np.array(run.service.ticker.durations_s()) * 1e3
    out = {
        "robots": a.robots,
        "seconds": a.seconds,
        "datagrams_sent": sent,
        "datagrams_read": read,
        "ranges_per_s": run.emulator.ranges / a.seconds,
        "read_rate_per_s_first_last": [float(busy[0]), float(busy[-1])] if len(busy) else None,
        "emulator_max_lag_ms": run.emulator.max_lag_ms,
        "tick_interval_late_ms": {
            "p50": float(np.percentile(late_ms, 50)),
            "p99": float(np.percentile(late_ms, 99)),
            "max": float(late_ms.max()),
        },
        "tick_compute_ms": {
            "p50": float(np.percentile(tick_ms, 50)),
            "p99": float(np.percentile(tick_ms, 99)),
        },
        "ticks": len(run.tick_wall_s),
        "late_ticks": run.service.ticker.late_ticks,
        "edges": len(run.service.session.engine.edges(0)),
    }
    print(
        f"{a.robots} robots (random, R = {a.radius} m), {a.seconds:g} s: emulator sent {sent} "
        f"datagrams ({out['ranges_per_s']:.0f} ranges/s), service read {read} "
        f"({read / max(sent, 1):.4f} of them); max emulator lag {run.emulator.max_lag_ms:.1f} ms\n"
        f"  read rate first/last 0.25 s window: {out['read_rate_per_s_first_last']} datagrams/s\n"
        f"  tick interval minus period: p50 {out['tick_interval_late_ms']['p50']:.1f} ms, "
        f"p99 {out['tick_interval_late_ms']['p99']:.1f} ms, max {out['tick_interval_late_ms']['max']:.1f} ms; "
        f"tick compute p50 {out['tick_compute_ms']['p50']:.1f} ms, p99 {out['tick_compute_ms']['p99']:.1f} ms "
        f"(period {period_s * 1e3:.0f} ms); {out['ticks']} ticks, {out['late_ticks']} late; "
        f"{out['edges']} edges"
    )
    res = Path(__file__).resolve().parent / "results" / "bench_service_load.json"
    res.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
