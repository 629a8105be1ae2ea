"""Range report to published estimate: 25 robots + UAV at 10 Hz through the real service.

For every range report, the time from its arrival (its receive t_ns) to the publication of
the first estimate that used it (the first tick whose time is at or after the arrival),
p50/p99; the reference is the tick period (a report waits on average half of it).

    .venv/bin/python benchmarks/bench_service_latency.py [--seconds 5] [--robots 25]
"""

from __future__ import annotations

import argparse
import bisect
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _service_run import run_service

from bridges.emulator import EmulatorConfig


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--robots", type=int, default=25, help="robots, the UAV node included")
    p.add_argument("--seconds", type=float, default=5.0)
    p.add_argument("--tick-hz", type=float, default=10.0)
    a = p.parse_args()
    emu = EmulatorConfig(robots=a.robots, radius_m=0.4, noise_std_m=0.01, rate_hz=10.0)
    run = run_service(emu, a.seconds, tick_hz=a.tick_hz)
    tick_t = [t for t, _, _ in run.ticks]
    lat_ms = []
    for r in run.report_ns:
        k = bisect.bisect_left(tick_t, r)  # the first tick at or after the arrival used it
        if k < len(run.ticks):
            lat_ms.append((run.ticks[k][2] - r) / 1e6)
    fresh_ms = [(pub - newest) / 1e6 for _, newest, pub in run.ticks if newest > 0]
    compute_ms = [(pub - t) / 1e6 for t, _, pub in run.ticks]
    period_ms = 1000.0 / a.tick_hz
    lat = np.array(lat_ms)
    out = {
        "robots": a.robots,
        "tick_hz": a.tick_hz,
        "seconds": a.seconds,
        "reports": len(run.report_ns),
        "ticks": len(run.ticks),
        "report_to_estimate_ms": {
            "p50": float(np.percentile(lat, 50)),
            "p99": float(np.percentile(lat, 99)),
            "max": float(lat.max()),
        },
        "newest_report_to_publish_ms_p50": float(np.percentile(fresh_ms, 50)),
        "tick_compute_and_publish_ms": {
            "p50": float(np.percentile(compute_ms, 50)),
            "p99": float(np.percentile(compute_ms, 99)),
        },
        "p50_over_half_period": float(np.percentile(lat, 50) / (period_ms / 2)),
        "late_ticks": run.service.ticker.late_ticks if run.service else None,
    }
    print(
        f"{a.robots} robots, {a.tick_hz:g} Hz ticks, {a.seconds:g} s: {out['reports']} reports, "
        f"{out['ticks']} ticks\n"
        f"  report -> first estimate using it: p50 {out['report_to_estimate_ms']['p50']:.1f} ms, "
        f"p99 {out['report_to_estimate_ms']['p99']:.1f} ms (tick period {period_ms:.0f} ms; "
        f"p50 / half period = {out['p50_over_half_period']:.2f})\n"
        f"  tick compute+publish: p50 {out['tick_compute_and_publish_ms']['p50']:.1f} ms, "
        f"p99 {out['tick_compute_and_publish_ms']['p99']:.1f} ms; late ticks {out['late_ticks']}"
    )
    res = Path(__file__).resolve().parent / "results" / "bench_service_latency.json"
    res.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
