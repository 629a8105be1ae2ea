"""Each tick's CPU in a large session driven offline (no sockets, no pacing): the spread of
what the live service's engine thread spends a tick on, and which ticks are the slow ones.

The session is `run_synthetic`'s: the emulator's datagrams (through gateways beyond 249
robots) fed to the bridge and the engine, ticks every 100 ms of session time. Each tick's
CPU is `time.thread_time` around `Session.tick` (landing the ranges, the engine's tick with
its status, scoring and publishing to the session's listeners). CPU, not wall: compare two
versions by running both at once (old code with PYTHONPATH on a `git archive`, or
DCL_GCS_KERNEL=numpy for the numpy step), so that the load hits both.

    .venv/bin/python benchmarks/bench_session_ticks.py [--method dcl-sparse] [--robots 10000]
        [--seconds 20] [--skip 20]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the CLI: before numpy loads

import argparse
import time
from typing import Any

import numpy as np

from bridges.emulator import EmulatorConfig
from dcl_gcs.app.session import Session
from dcl_gcs.app.synthetic import run_synthetic
from dcl_gcs.engine import STATUS_EVERY, EngineConfig
from dcl_gcs.fused_step import kernel_name


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--method", default="dcl-sparse")
    ap.add_argument("--robots", type=int, default=10_000)
    ap.add_argument("--seconds", type=float, default=20.0, help="session time (default 20)")
    ap.add_argument("--rate", type=float, default=1.0, help="range reports per robot per s")
    ap.add_argument("--skip", type=int, default=20, help="cold-start ticks left out")
    args = ap.parse_args()
    log: list[tuple[int, float]] = []
    tick = Session.tick

    def timed(self: Session, *a: Any, **k: Any) -> Any:
        c0 = time.thread_time()
        out = tick(self, *a, **k)
        log.append((self.engine.tick, time.thread_time() - c0))
        return out

    Session.tick = timed  # type: ignore[method-assign]  # this script's probe, nothing else's
    emu = EmulatorConfig(
        formation="random",
        robots=args.robots,
        side_m=float(np.sqrt(args.robots)),
        radius_m=1.5,
        noise_std_m=0.01,
        rate_hz=args.rate,
        gateways=4 if args.robots > 249 else 0,
        seed=0,
    )
    t0 = time.perf_counter()
    run_synthetic(emu, args.seconds, EngineConfig(radius_m=1.5, method=args.method))
    wall = time.perf_counter() - t0
    ticks = np.array([t for t, _ in log[args.skip :]])
    cpu_ms = np.array([c for _, c in log[args.skip :]]) * 1e3
    graph = (ticks - 1) % STATUS_EVERY == 0  # the ticks that began a status cycle
    print(
        f"{args.method}, {args.robots} robots, {args.seconds:g} s at {args.rate:g} Hz, kernel "
        f"{kernel_name()}: {len(log)} ticks in {wall:.0f} s wall (load {os.getloadavg()[0]:.1f})"
    )
    print(
        f"tick CPU past the first {args.skip}: p50 {np.median(cpu_ms):.1f}, "
        f"p90 {np.quantile(cpu_ms, 0.9):.1f}, p99 {np.quantile(cpu_ms, 0.99):.1f}, "
        f"max {cpu_ms.max():.1f} ms; the status cycle's first ticks: median "
        f"{np.median(cpu_ms[graph]):.1f} ms, the others {np.median(cpu_ms[~graph]):.1f} ms"
    )
    slow = np.argsort(cpu_ms)[-6:][::-1]
    print("slowest ticks:", ", ".join(f"#{ticks[k]} {cpu_ms[k]:.0f} ms" for k in slow))


if __name__ == "__main__":
    main()
