"""Ingest throughput: datagram bytes to RangeReports (with stats) vs bare pymavlink
`parse_buffer` on the same datagrams, in the same run.

    .venv/bin/python benchmarks/bench_ingest.py [--robots 100] [--seconds 3] [--signed]
"""

from __future__ import annotations

import argparse
import time

from bridges.emulator import EmulatorConfig, Swarm
from bridges.ingest import Ingest, IngestConfig
from bridges.mavlink import dialect


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--robots", type=int, default=100)
    p.add_argument("--seconds", type=float, default=3.0, help="emulated seconds of traffic")
    p.add_argument("--signed", action="store_true")
    p.add_argument("--repeat", type=int, default=3)
    a = p.parse_args()
    key = bytes(range(32)) if a.signed else None
    cfg = EmulatorConfig(formation="random", robots=a.robots, radius_m=0.2, seed=0, signing_key=key)
    sw = Swarm(cfg)
    dgs = [(d.t_ns, d.data) for d in sw.datagrams(a.seconds)]
    d = dialect()

    def bare() -> int:
        mav = d.MAVLink(None, 255, 0)
        mav.robust_parsing = True
        if key is not None:
            mav.signing.secret_key = key
        n = 0
        for _, data in dgs:
            n += len(mav.parse_buffer(data) or ())
        return n

    def ours() -> int:
        ing = Ingest(IngestConfig(signing_key=key))
        n = 0
        for t, data in dgs:
            n += len(ing.feed(data, t, "udp"))
        ing.stats(dgs[-1][0])
        return n

    best = {"bare": float("inf"), "ingest": float("inf")}
    for _ in range(a.repeat):
        for name, fn in (("bare", bare), ("ingest", ours)):
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    n_frames = bare()
    fps = {k: n_frames / v for k, v in best.items()}
    print(
        f"{len(dgs)} datagrams, {n_frames} frames ({'signed' if key else 'unsigned'}), "
        f"{a.robots} robots; best of {a.repeat}"
    )
    print(f"bare pymavlink parse_buffer: {fps['bare']:>10,.0f} frames/s")
    print(f"bridges Ingest.feed:         {fps['ingest']:>10,.0f} frames/s  (events + stats)")
    print(f"ratio ingest / bare: {fps['ingest'] / fps['bare']:.2f}  (issue asks >= 0.70)")


if __name__ == "__main__":
    main()
