"""Emulator scale: 200 robots x mean degree 8 x 10 Hz, generated offline and sent in real
time over loopback UDP to a counting receiver in the same process.

    .venv/bin/python benchmarks/bench_emulator.py [--robots 200] [--degree 8] [--rate 10] [--seconds 5]
"""

from __future__ import annotations

import argparse
import asyncio
import time

import numpy as np

from bridges.emulator import EmulatorConfig, EmulatorStats, Swarm, run_emulator
from bridges.links import open_link
from dcl_gcs.scenario import make_scenario


def radius_for_degree(robots: int, degree: float, seed: int) -> float:
    """The radius giving the requested mean degree on the seed's random formation."""
    truth = make_scenario("random", robots, seed=seed, emitter="none").truth_m
    i, j = np.triu_indices(robots, 1)
    dist = np.sort(np.linalg.norm(truth[i] - truth[j], axis=1))
    return float(dist[round(degree * robots / 2) - 1])


async def realtime(cfg: EmulatorConfig, seconds: float) -> tuple[EmulatorStats, int, int]:
    got = {"datagrams": 0, "bytes": 0}

    def on_data(data: bytes, name: str, peer: object) -> None:
        got["datagrams"] += 1
        got["bytes"] += len(data)

    rx = await open_link("udpin:127.0.0.1:0", on_data)
    host, port = rx.local_address
    stats = await run_emulator(cfg, f"udpout:{host}:{port}", asyncio.Event(), seconds)
    await asyncio.sleep(0.2)
    await rx.close()
    return stats, got["datagrams"], got["bytes"]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--robots", type=int, default=200)
    p.add_argument("--degree", type=float, default=8.0)
    p.add_argument("--rate", type=float, default=10.0)
    p.add_argument("--seconds", type=float, default=5.0)
    a = p.parse_args()
    r = radius_for_degree(a.robots, a.degree, 0)
    cfg = EmulatorConfig(
        formation="random", robots=a.robots, radius_m=r, rate_hz=a.rate, seed=0, noise_std_m=0.01
    )
    sw = Swarm(cfg)
    t0 = time.perf_counter()
    n = sum(1 for _ in sw.datagrams(a.seconds))
    wall = time.perf_counter() - t0
    st = sw.stats
    ground = st.ranges - st.ticks * (a.robots - 1)  # without the UAV's reports to everyone
    print(
        f"{a.robots} robots (1 UAV), R = {r:.4f} m, mean ground degree "
        f"{ground / st.ticks / a.robots:.2f}, {a.rate:g} Hz"
    )
    print(
        f"offline: {a.seconds:g} emulated s in {wall:.3f} s wall = {a.seconds / wall:.1f}x real time "
        f"({st.ranges / wall:,.0f} range frames/s generated; {n} datagrams)"
    )
    stats, rx_dg, rx_bytes = asyncio.run(realtime(cfg, a.seconds))
    target = st.ranges / a.seconds
    print(
        f"real time: {stats.ranges / stats.duration_s:,.0f} range frames/s sent over "
        f"{stats.duration_s:.2f} s (target {target:,.0f}/s), max lag {stats.max_lag_ms:.1f} ms; "
        f"receiver got {rx_dg}/{stats.datagrams} datagrams, {rx_bytes:,} bytes"
    )


if __name__ == "__main__":
    main()
