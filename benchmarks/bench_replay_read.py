"""Replay speed of a recorded session: reading alone, and the whole replay pipeline.

A 25-robot, 10 Hz emulator session (radius 1.5 m: each robot ranges to the 24 others,
6,000 ranges/s) is recorded through the service path (`Session.on_data` per datagram, a
tick every 100 ms with 20 iterations), then read back:
  read:   `iter_session_events` alone (RawFrame, Tick, Control, RecordedEstimate)
  replay: the same events through a fresh Session (Ingest.feed + Localizer.step per tick)
Figures are x real time (session seconds / wall seconds), best of --repeat.

Run: .venv/bin/python benchmarks/bench_replay_read.py [--seconds 10] [--repeat 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path


def record(path: Path, seconds: float) -> int:
    """Record the session; returns the number of ticks."""
    from bridges.emulator import EmulatorConfig, Swarm
    from bridges.ingest import Ingest
    from dcl_gcs.app.session import Session
    from dcl_gcs.engine import Localizer
    from logs.recorder import Recorder

    swarm = Swarm(EmulatorConfig(robots=25, radius_m=1.5, noise_std_m=0.01, seed=0))
    tick_ns = 100_000_000
    next_tick = tick_ns
    ticks = 0
    with Recorder(path, {"config": {"method": "dcl-sparse"}}) as rec:
        session = Session(Localizer(), Ingest(), rec)
        session.control(session.start_control(0))
        for dg in swarm.datagrams(seconds):
            while dg.t_ns >= next_tick:
                session.tick(next_tick)
                next_tick += tick_ns
                ticks += 1
            session.on_data(dg.data, dg.t_ns, "udp:14550")
    return ticks


def read(path: Path) -> int:
    from logs.replay_source import iter_session_events

    return sum(1 for _ in iter_session_events(path))


def replay(path: Path) -> int:
    from bridges.ingest import Ingest
    from dcl_gcs.app.session import Session
    from dcl_gcs.engine import Localizer
    from logs.replay_source import RawFrame, Tick, iter_session_events

    session = Session(Localizer(), Ingest())
    for ev in iter_session_events(path):
        if isinstance(ev, RawFrame):
            session.on_data(ev.data, ev.t_ns, ev.link)
        elif isinstance(ev, Tick):
            session.tick(ev.t_ns, ev.iterations)
    return session.counters.ticks


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "session.mcap"
        ticks = record(path, args.seconds)
        best: dict[str, float] = {}
        counts: dict[str, int] = {}
        for name, fn in (("read", read), ("replay", replay)):
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                counts[name] = fn(path)
                best[name] = min(best.get(name, float("inf")), time.perf_counter() - t0)
        size = path.stat().st_size
    print(f"session: 25 robots, {args.seconds:.0f} s, {ticks} ticks, {size / 1e6:.2f} MB")
    for name in ("read", "replay"):
        print(
            f"{name:<7} {best[name]:.3f} s = {args.seconds / best[name]:6.1f}x real time "
            f"({counts[name]:,} {'events' if name == 'read' else 'ticks'})"
        )


if __name__ == "__main__":
    main()
