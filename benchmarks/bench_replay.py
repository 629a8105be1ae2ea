"""Replay speed of a recorded 25-robot + UAV, 10 Hz session (target >= 20x real time), and
what recording costs the live path (target <= 20%), measured in the same run.

    .venv/bin/python benchmarks/bench_replay.py [--seconds 60] [--repeat 3]
    .venv/bin/python benchmarks/bench_replay.py --robots 200 --radius 0.15   # issue 14: >= 15x

--robots other than 25 records a random formation (as bench_console's 200 robots) instead
of the lattice.

The replay runs as `dcl-gcs replay --verify` does (one BLAS thread, as `cli.main`
sets); its speed is the best of --repeat runs, by wall clock and by the process's CPU time
(the CPU figure holds on a machine others load: compare code with it).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the CLI: before numpy loads

import argparse
import tempfile
import time
from pathlib import Path

from bridges.emulator import EmulatorConfig
from dcl_gcs.app.replay import ReplayOptions, replay_file
from dcl_gcs.app.synthetic import run_synthetic


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--seconds", type=float, default=60.0, help="length of the session (default 60)"
    )
    ap.add_argument("--repeat", type=int, default=3, help="replays, the best kept (default 3)")
    ap.add_argument("--robots", type=int, default=25, help="robots, UAV included (default 25)")
    ap.add_argument("--radius", type=float, default=0.4, help="sensing radius, m (default 0.4)")
    args = ap.parse_args()
    if args.robots == 25:
        emu = EmulatorConfig(robots=25, radius_m=args.radius, noise_std_m=0.01, seed=1)
    else:
        emu = EmulatorConfig(
            formation="random", robots=args.robots, radius_m=args.radius, noise_std_m=0.01, seed=0
        )
    target = 20 if args.robots <= 25 else 15
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "session.mcap"
        t0 = time.perf_counter()
        run_synthetic(emu, args.seconds)
        live_plain = time.perf_counter() - t0
        t0 = time.perf_counter()
        session = run_synthetic(emu, args.seconds, record_to=path)
        live_rec = time.perf_counter() - t0
        size_mb = path.stat().st_size / 1e6
        wall = cpu = float("inf")
        for _ in range(max(1, args.repeat)):
            t0, c0 = time.perf_counter(), time.process_time()
            result = replay_file(path, ReplayOptions(verify=True))
            wall = min(wall, time.perf_counter() - t0)
            cpu = min(cpu, time.process_time() - c0)
    print(
        f"session: {args.seconds:.0f} s, {args.robots} robots (UAV included), 10 Hz: {session.counters.frames} datagrams, {session.counters.ranges} ranges, {session.counters.ticks} ticks, {size_mb:.1f} MB"
    )
    cost = live_rec / live_plain - 1
    print(
        f"live path (decode + engine ticks) without recording {live_plain:.2f} s, with {live_rec:.2f} s: "
        f"recording costs {100 * cost:.0f}%  [{'PASS' if cost <= 0.2 else 'FAIL'} <= 20%]"
    )
    speed = args.seconds / wall
    print(
        f"replay --verify: {wall:.2f} s for {args.seconds:.0f} s recorded = {speed:.1f}x real time "
        f"[{'PASS' if speed >= target else 'FAIL'} >= {target}x]; {result.compared} estimates compared, {result.mismatches} differ"
    )
    print(f"replay --verify CPU time: {cpu:.2f} s = {args.seconds / cpu:.1f}x real time")


if __name__ == "__main__":
    main()
